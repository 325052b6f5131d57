#include "deployment.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <filesystem>
#include <regex>
#include <set>
#include <sstream>

#include "spacemind/cli.hpp"
#include "spacemind/core/registry.hpp"

namespace sm {

namespace {

using cli::closest;

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s;
}

bool valid_name(const std::string& s) { return std::regex_match(s, std::regex("[a-z][a-z0-9_]*")); }

class Parser {
 public:
  Parser(std::string file, const Registry& reg, const std::map<std::string, std::string>& overrides)
      : file_(std::move(file)), reg_(reg), overrides_(overrides) {}

  LoadResult run() {
    LoadResult result;
    tinyxml2::XMLDocument doc;
    auto rc = doc.LoadFile(file_.c_str());
    if (rc == tinyxml2::XML_ERROR_FILE_NOT_FOUND || rc == tinyxml2::XML_ERROR_FILE_COULD_NOT_BE_OPENED) {
      error(0, "cannot open the deployment file", "check the path");
      result.errors = errors_;
      return result;
    }
    if (rc != tinyxml2::XML_SUCCESS) {
      error(doc.ErrorLineNum(), std::string("malformed XML: ") + (doc.ErrorStr() ? doc.ErrorStr() : "?"),
            "fix the XML syntax (every element closed, attribute values quoted)");
      result.errors = errors_;
      return result;
    }
    const auto* root = doc.RootElement();
    if (!root || std::string(root->Name()) != "deployment") {
      error(root ? root->GetLineNum() : 1, "the root element must be <deployment>",
            "<deployment name=\"...\" domain=\"0\"> ... </deployment>");
      result.errors = errors_;
      return result;
    }
    Deployment d;
    d.file = file_;
    // extends="base.xml": the base's system, then this file's changes (replace by name, <omit>, add)
    parse_with_bases(root, d, false, 0);
    if (d.processes.empty())
      error(root->GetLineNum(), "the deployment has no <process>",
            "add <process name=\"main\"><component name=\"...\" type=\"...\"/></process>");
    for (const auto& [name, value] : overrides_) {
      const std::string& wanted = name;  // a lambda may not capture a structured binding before C++20 (clang)
      auto it = std::find_if(d.args.begin(), d.args.end(), [&](const ArgDecl& a) { return a.name == wanted; });
      if (it == d.args.end()) {
        std::vector<std::string> known;
        for (const auto& a : d.args) known.push_back(a.name);
        std::string near = closest(name, known);
        error(root->GetLineNum(), "unknown argument '" + name + "'",
              known.empty() ? "this deployment declares no <arg>"
                            : (near.empty() ? "" : "did you mean '" + near + "'? ") + "arguments: " + join(known));
      } else {
        it->value = value;
      }
    }
    apply_defaults(d, reg_, errors_);
    check_components(d, reg_, errors_);
    for (auto& e : check_hosts(d)) errors_.push_back(std::move(e));
    result.errors = errors_;
    if (errors_.empty()) result.deployment = std::move(d);
    return result;
  }

 private:
  void error(int line, std::string message, std::string fix = {}) {
    errors_.push_back(Diagnostic{file_, line, std::move(message), std::move(fix)});
  }

  void check_attributes(const tinyxml2::XMLElement* e, const std::set<std::string>& allowed) {
    for (auto* a = e->FirstAttribute(); a; a = a->Next()) {
      if (!allowed.count(a->Name())) {
        std::vector<std::string> v(allowed.begin(), allowed.end());
        std::string near = closest(a->Name(), v);
        error(e->GetLineNum(), std::string("unknown attribute '") + a->Name() + "' on <" + e->Name() + ">",
              near.empty() ? "allowed attributes: " + join(v) : "did you mean '" + near + "'? allowed: " + join(v));
      }
    }
  }

  std::string required_attr(const tinyxml2::XMLElement* e, const char* attr, const std::string& example) {
    const char* v = e->Attribute(attr);
    if (!v || !*v) {
      error(e->GetLineNum(), std::string("<") + e->Name() + "> needs a '" + attr + "' attribute", example);
      return {};
    }
    return v;
  }

  bool parse_int(const tinyxml2::XMLElement* e, const char* attr, int lo, int hi, int* out) {
    const char* v = e->Attribute(attr);
    if (!v) return false;
    try {
      std::size_t used = 0;
      int x = std::stoi(v, &used);
      if (used != std::string(v).size() || x < lo || x > hi) throw std::out_of_range("range");
      *out = x;
      return true;
    } catch (const std::exception&) {
      error(e->GetLineNum(),
            std::string("'") + attr + "' must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi) + ", got '" + v + "'",
            std::string(attr) + "=\"" + std::to_string(lo) + "\"");
      return false;
    }
  }

  bool parse_bool(const tinyxml2::XMLElement* e, const char* attr, bool* out) {
    const char* v = e->Attribute(attr);
    if (!v) return false;
    std::string s = v;
    if (s == "true")
      *out = true;
    else if (s == "false")
      *out = false;
    else {
      error(e->GetLineNum(), std::string("'") + attr + "' must be true or false, got '" + s + "'", std::string(attr) + "=\"true\"");
      return false;
    }
    return true;
  }

  void parse_env(const tinyxml2::XMLElement* e, std::map<std::string, std::string>& env) {
    check_attributes(e, {"name", "value"});
    std::string n = required_attr(e, "name", "<env name=\"VAR\" value=\"text\"/>");
    const char* v = e->Attribute("value");
    if (!n.empty()) env[n] = v ? v : "";
  }

  // merging: this file extends a base already parsed into d: an <arg>, <service> or <process> of an
  // existing name replaces it (in place), <omit service|process="name"/> removes one, the rest is added.
  void parse_root(const tinyxml2::XMLElement* root, Deployment& d, bool merging) {
    check_attributes(root, {"name", "domain", "transport", "extends", "discovery", "security"});
    if (const char* sec = root->Attribute("security")) {
      d.security = sec;
      if (d.security != "none" && d.security.front() != '/')  // a PKI folder, relative to this file
        d.security = std::filesystem::absolute(std::filesystem::path(file_).parent_path() / d.security).lexically_normal().string();
    }
    d.line = root->GetLineNum();
    if (const char* disc = root->Attribute("discovery")) {
      d.discovery = disc;
      if (d.discovery != "peers" && d.discovery != "multicast")
        error(root->GetLineNum(), "unknown discovery '" + d.discovery + "'",
              "discovery=\"peers\" (unicast to every <host>'s address) or \"multicast\" (where the network carries it)");
    }
    d.name = required_attr(root, "name", "<deployment name=\"demo\" domain=\"0\">");
    parse_int(root, "domain", 0, 232, &d.domain_id);
    if (const char* t = root->Attribute("transport")) d.transport = t;
    if (d.transport != "loopback" && d.transport != "tuned" && d.transport.find(".xml") == std::string::npos)
      error(root->GetLineNum(), "unknown transport '" + d.transport + "'",
            "transport=\"loopback\" (tests, one machine), \"tuned\" (all interfaces) or a Fast DDS profile .xml path");
    std::set<std::string> process_names, service_names;  // declared in this file
    for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      std::string tag = e->Name();
      if (tag == "omit" && merging) {
        check_attributes(e, {"service", "process"});
        const char* sv = e->Attribute("service");
        const char* pr = e->Attribute("process");
        if (!sv == !pr) {
          error(e->GetLineNum(), "<omit> names one service or one process", "<omit service=\"sim\"/> or <omit process=\"evolution\"/>");
          continue;
        }
        const std::string what = sv ? sv : pr;
        const std::size_t before = sv ? d.services.size() : d.processes.size();
        if (sv)
          d.services.erase(std::remove_if(d.services.begin(), d.services.end(), [&](const ServiceDecl& x) { return x.name == what; }),
                           d.services.end());
        else
          d.processes.erase(std::remove_if(d.processes.begin(), d.processes.end(), [&](const ProcessDecl& x) { return x.name == what; }),
                            d.processes.end());
        if ((sv ? d.services.size() : d.processes.size()) == before)
          error(e->GetLineNum(), std::string("<omit>: the base deployment has no ") + (sv ? "service" : "process") + " '" + what + "'",
                "check the name in the extended file");
      } else if (tag == "host") {
        check_attributes(e, {"name", "address"});
        HostDecl h;
        h.line = e->GetLineNum();
        h.name = required_attr(e, "name", "<host name=\"flight\" address=\"10.0.0.1\"/>");
        h.address = required_attr(e, "address", "address=\"10.0.0.1\" (how the other hosts reach it)");
        if (!h.name.empty() && !valid_name(h.name))
          error(h.line, "host name '" + h.name + "' is not a lower-case identifier", "name=\"flight\"");
        auto same = std::find_if(d.hosts.begin(), d.hosts.end(), [&](const HostDecl& o) { return o.name == h.name; });
        if (merging && same != d.hosts.end())
          *same = std::move(h);
        else
          d.hosts.push_back(std::move(h));
      } else if (tag == "env") {
        parse_env(e, d.env);
      } else if (tag == "arg") {
        parse_arg(e, d, merging);
      } else if (tag == "defaults") {
        parse_defaults(e, d, merging);
      } else if ((tag == "service" || tag == "process") && merging && place_on_host(e, d)) {
        continue;  // <service name="redis" host="io"/>: the base's service, placed on a host
      } else if (tag == "service") {
        ServiceDecl s = parse_service(e);
        if (!s.name.empty() && !service_names.insert(s.name).second)
          error(e->GetLineNum(), "duplicate service name '" + s.name + "'", "give each service a unique name");
        auto same = std::find_if(d.services.begin(), d.services.end(), [&](const ServiceDecl& o) { return o.name == s.name; });
        if (merging && same != d.services.end())
          *same = std::move(s);
        else
          d.services.push_back(std::move(s));
      } else if (tag == "process") {
        ProcessDecl p = parse_process(e);
        if (!p.name.empty() && !process_names.insert(p.name).second)
          error(e->GetLineNum(), "duplicate process name '" + p.name + "'", "give each process a unique name");
        auto same = std::find_if(d.processes.begin(), d.processes.end(), [&](const ProcessDecl& o) { return o.name == p.name; });
        if (merging && same != d.processes.end())
          *same = std::move(p);
        else
          d.processes.push_back(std::move(p));
      } else {
        std::string near = closest(tag, {"arg", "env", "defaults", "host", "service", "process", "omit"});
        error(e->GetLineNum(),
              "unknown element <" + tag + "> in <deployment>" + (tag == "omit" ? " (only in a file that extends another)" : ""),
              near.empty() ? "allowed: <arg>, <env>, <defaults>, <host>, <service>, <process> (and <omit> with extends=)"
                           : "did you mean <" + near + ">?");
      }
    }
  }

  // <arg name default doc>: in an extending file, one of the base's names replaces its default.
  void parse_arg(const tinyxml2::XMLElement* e, Deployment& d, bool merging) {
    check_attributes(e, {"name", "default", "doc"});
    ArgDecl a;
    a.name = required_attr(e, "name", "<arg name=\"task\" default=\"rendezvous-hold-front\"/>");
    a.value = e->Attribute("default") ? e->Attribute("default") : "";
    a.doc = e->Attribute("doc") ? e->Attribute("doc") : "";
    a.line = e->GetLineNum();
    if (!a.name.empty() && !valid_name(a.name))
      error(a.line, "argument name '" + a.name + "' must be lower case letters, digits and '_'", "name=\"episode_dir\"");
    auto same = std::find_if(d.args.begin(), d.args.end(), [&](const ArgDecl& o) { return o.name == a.name; });
    if (merging && same != d.args.end() && !own_args_.count(a.name)) {
      if (!e->Attribute("doc")) a.doc = same->doc;
      own_args_.insert(a.name);
      *same = std::move(a);  // the extending file's default
    } else {
      if (same != d.args.end()) error(a.line, "duplicate argument '" + a.name + "'", "give each <arg> a unique name");
      if (merging) own_args_.insert(a.name);
      d.args.push_back(std::move(a));
    }
  }

  // <defaults><param name value/>...: in an extending file, one of the base's names replaces its value.
  void parse_defaults(const tinyxml2::XMLElement* e, Deployment& d, bool merging) {
    check_attributes(e, {});
    for (auto* p = e->FirstChildElement(); p; p = p->NextSiblingElement()) {
      if (std::string(p->Name()) != "param") {
        error(p->GetLineNum(), std::string("unknown element <") + p->Name() + "> in <defaults>", "<param name=\"...\" value=\"...\"/>");
        continue;
      }
      check_attributes(p, {"name", "value"});
      DefaultDecl def;
      def.name = required_attr(p, "name", "<param name=\"model\" value=\"${arg.model}\"/>");
      def.value = p->Attribute("value") ? p->Attribute("value") : "";
      def.line = p->GetLineNum();
      if (!p->Attribute("value"))
        error(def.line, "<param name=\"" + def.name + "\"> in <defaults> needs a 'value' attribute", "value=\"...\"");
      auto same = std::find_if(d.defaults.begin(), d.defaults.end(), [&](const DefaultDecl& o) { return o.name == def.name; });
      if (merging && same != d.defaults.end() && !own_defaults_.count(def.name)) {
        own_defaults_.insert(def.name);
        *same = std::move(def);  // the extending file's value
        continue;
      }
      if (same != d.defaults.end())
        error(def.line, "default '" + def.name + "' set twice (first at line " + std::to_string(same->line) + ")");
      if (merging) own_defaults_.insert(def.name);
      if (!def.name.empty()) d.defaults.push_back(std::move(def));
    }
  }

  // A file that extends another: its base first (recursively, at most 4 deep), then the file itself.
  void parse_with_bases(const tinyxml2::XMLElement* root, Deployment& d, bool merging, int depth) {
    const char* base = root->Attribute("extends");
    if (!base) {
      parse_root(root, d, merging);
      return;
    }
    const std::string child = file_;
    const std::string base_path =
        base[0] == '/' ? std::string(base) : (std::filesystem::path(child).parent_path() / base).lexically_normal().string();
    tinyxml2::XMLDocument base_doc;
    if (depth >= 4) {
      error(root->GetLineNum(), "extends=\"" + std::string(base) + "\": more than 4 levels of extends (a loop?)",
            "extend a file that does not extend this one");
    } else if (base_doc.LoadFile(base_path.c_str()) != tinyxml2::XML_SUCCESS || !base_doc.RootElement() ||
               std::string(base_doc.RootElement()->Name()) != "deployment") {
      error(root->GetLineNum(),
            "extends=\"" + std::string(base) + "\": cannot read a <deployment> from " + base_path +
                (base_doc.ErrorStr() ? std::string(" (") + base_doc.ErrorStr() + ")" : ""),
            "name a deployment file, relative to this one: extends=\"episode.xml\"");
    } else {
      file_ = base_path;
      parse_with_bases(base_doc.RootElement(), d, merging, depth + 1);
      file_ = child;
    }
    own_args_.clear();
    own_defaults_.clear();
    parse_root(root, d, true);
  }

  // In a file that extends another, a <service> or <process> with only a name and a host places the
  // base's one on that host (the rest of it unchanged). False when e is not such an element.
  bool place_on_host(const tinyxml2::XMLElement* e, Deployment& d) {
    const char *name = e->Attribute("name"), *host = e->Attribute("host");
    if (!name || !host || e->FirstChildElement() || e->FirstAttribute()->Next()->Next()) return false;
    const bool service = std::string(e->Name()) == "service";
    for (auto& s : d.services)
      if (service && s.name == name) return s.host = host, true;
    for (auto& p : d.processes)
      if (!service && p.name == name) return p.host = host, true;
    error(e->GetLineNum(), std::string("the base deployment has no ") + e->Name() + " '" + name + "' to place on host " + host,
          "check the name in the extended file");
    return true;
  }

  ServiceDecl parse_service(const tinyxml2::XMLElement* e) {
    check_attributes(e, {"name", "type", "command", "port", "ready", "scene-reset", "host", "password-file", "password-env"});
    ServiceDecl s;
    s.line = e->GetLineNum();
    if (const char* h = e->Attribute("host")) s.host = h;
    s.name = required_attr(e, "name", "<service name=\"redis\" type=\"redis-server\"/>");
    if (!s.name.empty() && !valid_name(s.name))
      error(s.line, "service name '" + s.name + "' is not a lower-case identifier", "name=\"redis\"");
    s.type = required_attr(e, "type", "type=\"redis-server\" or type=\"exec\"");
    if (!s.type.empty() && s.type != "redis-server" && s.type != "exec")
      error(s.line, "unknown service type '" + s.type + "'", "type=\"redis-server\" or type=\"exec\"");
    if (const char* c = e->Attribute("command")) {
      std::istringstream in(c);
      for (std::string w; in >> w;) s.command.push_back(w);
    }
    if (s.type == "exec" && s.command.empty()) error(s.line, "an exec service needs a command", "command=\"program --port ${port}\"");
    if (const char* p = e->Attribute("port")) {
      if (std::string(p) == "auto")
        s.auto_port = true;
      else if (parse_int(e, "port", 1, 65535, &s.port))
        s.auto_port = false;
    }
    if (const char* r = e->Attribute("ready")) {
      s.ready = r;
      if (s.ready != "tcp" && s.ready != "none") error(s.line, "unknown ready check '" + s.ready + "'", "ready=\"tcp\" or ready=\"none\"");
    }
    parse_bool(e, "scene-reset", &s.scene_reset);
    for (auto [attr, out] : {std::pair{"password-file", &s.password_file}, std::pair{"password-env", &s.password_env}})
      if (const char* v = e->Attribute(attr)) *out = v;
    if (s.type != "redis-server" && !(s.password_file.empty() && s.password_env.empty()))
      error(s.line, "password-file and password-env are for a redis-server service", "remove them, or type=\"redis-server\"");
    for (auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement())
      error(c->GetLineNum(), std::string("<service> takes no child elements, found <") + c->Name() + ">");
    return s;
  }

  ProcessDecl parse_process(const tinyxml2::XMLElement* e) {
    check_attributes(e, {"name", "restart", "max-restarts", "required", "host"});
    ProcessDecl p;
    p.line = e->GetLineNum();
    if (const char* h = e->Attribute("host")) p.host = h;
    p.name = required_attr(e, "name", "<process name=\"sensors\">");
    if (!p.name.empty() && !valid_name(p.name))
      error(p.line, "process name '" + p.name + "' is not a lower-case identifier ([a-z][a-z0-9_]*)", "name=\"sensors\"");
    if (const char* r = e->Attribute("restart")) {
      std::string s = r;
      if (s == "never")
        p.restart = RestartPolicy::Never;
      else if (s == "on-failure")
        p.restart = RestartPolicy::OnFailure;
      else
        error(p.line, "unknown restart policy '" + s + "'", "restart=\"never\" or restart=\"on-failure\"");
    }
    parse_int(e, "max-restarts", 0, 1000, &p.max_restarts);
    parse_bool(e, "required", &p.required);
    for (auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      std::string tag = c->Name();
      if (tag == "env")
        parse_env(c, p.env);
      else if (tag == "component")
        p.components.push_back(parse_component(c));
      else {
        std::string near = closest(tag, {"env", "component"});
        error(c->GetLineNum(), "unknown element <" + tag + "> in <process>",
              near.empty() ? "allowed: <env>, <component>" : "did you mean <" + near + ">?");
      }
    }
    if (p.components.empty()) error(p.line, "process '" + p.name + "' has no <component>", "<component name=\"...\" type=\"...\"/>");
    return p;
  }

  ComponentDecl parse_component(const tinyxml2::XMLElement* e) {
    check_attributes(e, {"name", "type"});
    ComponentDecl c;
    c.line = e->GetLineNum();
    c.name = required_attr(e, "name", "<component name=\"camera\" type=\"demo.FramePublisher\"/>");
    if (!c.name.empty() && !valid_name(c.name))
      error(c.line, "component name '" + c.name + "' is not a lower-case identifier ([a-z][a-z0-9_]*)", "name=\"camera\"");
    c.type = required_attr(e, "type", "type=\"<registered type>\" (spacemind components lists them)");
    for (auto* p = e->FirstChildElement(); p; p = p->NextSiblingElement()) {
      std::string tag = p->Name();
      if (tag != "param") {
        error(p->GetLineNum(), "unknown element <" + tag + "> in <component>", "<param name=\"...\" value=\"...\"/>");
        continue;
      }
      check_attributes(p, {"name", "value"});
      std::string n = required_attr(p, "name", "<param name=\"rate_hz\" value=\"10\"/>");
      const char* v = p->Attribute("value");
      if (!v) {
        error(p->GetLineNum(), "<param name=\"" + n + "\"> needs a 'value' attribute", "value=\"...\"");
        continue;
      }
      if (n.empty()) continue;
      if (c.params.count(n)) {
        error(p->GetLineNum(), "parameter '" + n + "' set twice (first at line " + std::to_string(c.param_lines[n]) + ")",
              "keep one <param name=\"" + n + "\">");
        continue;
      }
      c.params[n] = v;
      c.param_lines[n] = p->GetLineNum();
    }
    return c;
  }

  std::string file_;
  const Registry& reg_;
  std::map<std::string, std::string> overrides_;
  std::vector<Diagnostic> errors_;
  std::set<std::string> own_args_, own_defaults_;  // what the extending file declared
};

}  // namespace

LoadResult load_deployment(const std::string& path, const Registry& registry, const std::map<std::string, std::string>& overrides) {
  return Parser(path, registry, overrides).run();
}

}  // namespace sm
