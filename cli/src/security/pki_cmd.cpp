// spacemind pki init|issue|revoke|list DIR: the PKI folder of dds_security.hpp.
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "dds_security.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/pki/pki.hpp"

namespace sm::security {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kOrganization = "SpaceMind";

struct Folder {
  fs::path dir;
  std::string key() const { return (dir / "ca.key").string(); }
  std::string cert() const { return (dir / "ca.pem").string(); }
  std::string index() const { return (dir / "index.json").string(); }
  std::string crl() const { return (dir / "crl.pem").string(); }
};

int fail(const std::string& what) {
  std::fprintf(stderr, "spacemind pki: %s\n", what.c_str());
  return exit_code::kFailed;
}

bool load_index(const Folder& f, json* index, std::string* error) {
  std::ifstream in(f.index());
  *index = json::parse(in, nullptr, false);
  if (!index->is_object()) {
    *error = f.index() + " is missing or not JSON: not a PKI folder (spacemind pki init " + f.dir.string() + ")";
    return false;
  }
  return true;
}

bool save_index(const Folder& f, const json& index, std::string* error) {
  return files::write_atomic(f.index(), index.dump(2) + "\n", error);
}

std::vector<long> revoked_serials(const json& index) {
  std::vector<long> out;
  for (const auto& s : index.value("revoked", json::array())) out.push_back(s.get<long>());
  return out;
}

int init(const Folder& f, int days) {
  std::error_code ec;
  if (fs::exists(f.key())) return fail(f.dir.string() + " already holds a CA (ca.key); issue or revoke identities in it");
  fs::create_directories(f.dir / "identities", ec);
  fs::create_directories(f.dir / "permissions", ec);
  ::chmod(f.dir.c_str(), 0700);
  std::string err;
  if (!pki::make_ca("SpaceMind CA " + f.dir.filename().string(), kOrganization, days, f.key(), f.cert(), &err)) return fail(err);
  const std::string gov = (f.dir / "governance.xml").string();
  if (!files::write_atomic(gov, governance_xml(), &err) ||
      !pki::sign_document(f.key(), f.cert(), governance_xml(), (f.dir / "governance.p7s").string(), &err) ||
      !pki::write_crl(f.key(), f.cert(), {}, days, f.crl(), &err))
    return fail(err);
  json index = {
      {"schema", "spacemind.pki/1"}, {"next_serial", 2}, {"days", days}, {"identities", json::object()}, {"revoked", json::array()}};
  if (!save_index(f, index, &err)) return fail(err);
  std::printf("pki: CA, governance and an empty revocation list in %s (the CA key ca.key is mode 600: keep it off the vehicles)\n",
              f.dir.c_str());
  return exit_code::kOk;
}

int issue_one(const Folder& f, json& index, const Role& role, int days) {
  std::string err;
  const long serial = index.value("next_serial", 2L);
  // the ground (Cyclone DDS) begins every handshake with the flight side (Fast DDS): see pki.hpp
  const std::string cn = role.name == "ground" ? pki::first_in_handshake(role.name, kOrganization) : role.name;
  const std::string key = (f.dir / "identities" / (role.name + ".key")).string(),
                    cert = (f.dir / "identities" / (role.name + ".pem")).string();
  if (!pki::issue_identity(f.key(), f.cert(), cn, kOrganization, serial, days, key, cert, &err)) return fail(err);
  const std::string perm = permissions_xml(role, pki::subject_name(cn, kOrganization), days);
  if (!files::write_atomic((f.dir / "permissions" / (role.name + ".xml")).string(), perm, &err) ||
      !pki::sign_document(f.key(), f.cert(), perm, (f.dir / "permissions" / (role.name + ".p7s")).string(), &err))
    return fail(err);
  // a re-issued role: its previous identity is revoked
  if (index["identities"].contains(role.name)) index["revoked"].push_back(index["identities"][role.name]["serial"]);
  index["identities"][role.name] = {
      {"serial", serial}, {"subject", pki::subject_name(cn, kOrganization)}, {"publish", role.publish}, {"subscribe", role.subscribe}};
  index["next_serial"] = serial + 1;
  std::printf("pki: %-10s serial %ld: publishes %zu, subscribes %zu topic(s)\n", role.name.c_str(), serial, role.publish.size(),
              role.subscribe.size());
  return exit_code::kOk;
}

int issue(const Folder& f, const std::string& deployment_file, const std::vector<std::string>& only, int days) {
  json index;
  std::string err;
  if (!load_index(f, &index, &err)) return fail(err);
  std::vector<Role> roles;
  if (!deployment_file.empty()) {
    auto r = load_deployment(deployment_file, Registry::instance());
    if (!r.ok()) return std::fputs(r.report().c_str(), stderr), exit_code::kInvalid;
    roles = process_roles(*r.deployment, Registry::instance());
  }
  for (const char* fixed : {"ground", "operator", "launcher"}) roles.push_back(fixed_role(fixed));
  std::vector<Role> chosen;
  for (const auto& name : only) {
    auto it = std::find_if(roles.begin(), roles.end(), [&](const Role& r) { return r.name == name; });
    chosen.push_back(it != roles.end() ? *it : fixed_role(name));  // not in the deployment: observer rights
  }
  if (only.empty()) chosen = roles;
  for (const auto& role : chosen)
    if (int rc = issue_one(f, index, role, days); rc != 0) return rc;
  if (!pki::write_crl(f.key(), f.cert(), revoked_serials(index), index.value("days", days), f.crl(), &err) || !save_index(f, index, &err))
    return fail(err);
  return exit_code::kOk;
}

int revoke(const Folder& f, const std::string& role) {
  json index;
  std::string err;
  if (!load_index(f, &index, &err)) return fail(err);
  if (!index["identities"].contains(role)) return fail("no identity '" + role + "' in " + f.dir.string());
  index["revoked"].push_back(index["identities"][role]["serial"]);
  index["identities"].erase(role);
  if (!pki::write_crl(f.key(), f.cert(), revoked_serials(index), index.value("days", 365), f.crl(), &err) || !save_index(f, index, &err))
    return fail(err);
  std::printf("pki: %s revoked (crl.pem names %zu serial(s)); participants that start from now on refuse it\n", role.c_str(),
              revoked_serials(index).size());
  return exit_code::kOk;
}

int list(const Folder& f) {
  json index;
  std::string err;
  if (!load_index(f, &index, &err)) return fail(err);
  for (auto it = index["identities"].begin(); it != index["identities"].end(); ++it)
    std::printf("%-12s serial %-4ld publishes %zu, subscribes %zu\n", it.key().c_str(), it.value().value("serial", 0L),
                it.value()["publish"].size(), it.value()["subscribe"].size());
  std::printf("revoked serials: %s\n", index["revoked"].dump().c_str());
  return exit_code::kOk;
}

}  // namespace

int pki_main(const std::vector<std::string>& words, const std::string& deployment_file, int days) {
  if (words.size() < 2) return fail("give an action and the PKI folder: init DIR | issue DIR [ROLE...] | revoke DIR ROLE | list DIR");
  const std::string action = words[0];
  const Folder f{words[1]};
  const std::vector<std::string> rest(words.begin() + 2, words.end());
  if (action == "init") return init(f, days);
  if (action == "issue") return issue(f, deployment_file, rest, days);
  if (action == "revoke") return rest.size() == 1 ? revoke(f, rest[0]) : fail("revoke DIR ROLE: give one role");
  if (action == "list") return list(f);
  return fail("unknown action '" + action + "' (init, issue, revoke, list)");
}

}  // namespace sm::security
