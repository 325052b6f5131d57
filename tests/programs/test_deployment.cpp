// Deployment XML validation: every error names file and line and says what to write instead.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>

#include "deployment.hpp"
#include "spacemind/core/registry.hpp"
#include "support/test_support.hpp"

namespace {

sm::LoadResult load(const std::string& name, const std::string& xml) {
  return sm::load_deployment(sm::test::write_temp_file(name, xml), sm::Registry::instance());
}

// The error list must contain one at file:line mentioning every fragment.
::testing::AssertionResult has_error(const sm::LoadResult& r, int line, std::vector<std::string> fragments) {
  for (const auto& e : r.errors) {
    if (e.line != line) continue;
    std::string all = e.str();
    bool ok = all.find(":" + std::to_string(line) + ": error: ") != std::string::npos;
    for (const auto& f : fragments) ok = ok && all.find(f) != std::string::npos;
    if (ok) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "no error at line " << line << " with the expected text; got:\n" << r.report();
}

TEST(Deployment, ShippedDemoIsValid) {
  auto r = sm::load_deployment(sm::test::source_dir() + "/deployment/demo.xml", sm::Registry::instance());
  ASSERT_TRUE(r.ok()) << r.report();
  EXPECT_EQ(r.deployment->processes.size(), 3u);
  ASSERT_EQ(r.deployment->services.size(), 1u);
  EXPECT_EQ(r.deployment->services[0].type, "redis-server");
}

TEST(Deployment, UnknownComponentTypeNamesLineAndSuggestsTheClosestType) {
  auto r = load("unknown_type.xml", R"(<deployment name="t" domain="1">
  <process name="p">
    <component name="cam" type="demo.FramePublisherr"/>
  </process>
</deployment>
)");
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(has_error(
      r, 3, {"unknown_type.xml:3", "unknown component type 'demo.FramePublisherr'", "did you mean type=\"demo.FramePublisher\""}));
}

TEST(Deployment, MissingRequiredParamNamesTheComponentLineAndTheParam) {
  // health.Monitor has defaults for everything; demo types too. Use an exec service var to force a
  // required param through a registered type that has one: the test registers its own.
  auto r = load("missing_param.xml", R"(<deployment name="t" domain="1">
  <process name="p">
    <component name="needy" type="test.NeedsPort"/>
  </process>
</deployment>
)");
  EXPECT_TRUE(has_error(r, 3, {"missing required parameter 'port'", "<param name=\"port\" value=\"...\"/>"}));
}

TEST(Deployment, BadParamValueNamesTheParamLineAndTheExpectedForm) {
  auto r = load("bad_value.xml", R"(<deployment name="t" domain="1">
  <process name="p">
    <component name="cam" type="demo.FramePublisher">
      <param name="width" value="640"/>
      <param name="rate_hz" value="fast"/>
    </component>
  </process>
</deployment>
)");
  EXPECT_TRUE(
      has_error(r, 5, {"parameter 'rate_hz' of 'cam'", "expects a number in Hz between 0.1 and 200", "'fast'", "fix: value=\"5\""}));
}

TEST(Deployment, DuplicateComponentNameNamesBothLines) {
  auto r = load("dup.xml", R"(<deployment name="t" domain="1">
  <process name="a">
    <component name="cam" type="demo.FramePublisher"/>
  </process>
  <process name="b">
    <component name="cam" type="demo.FrameCounter"/>
  </process>
</deployment>
)");
  EXPECT_TRUE(has_error(r, 6, {"duplicate component name 'cam' (first defined at line 3)", "unique name"}));
}

TEST(Deployment, DuplicateProcessNameIsAnError) {
  auto r = load("dup_proc.xml", R"(<deployment name="t" domain="1">
  <process name="a"><component name="x" type="demo.FrameCounter"/></process>
  <process name="a"><component name="y" type="demo.FrameCounter"/></process>
</deployment>
)");
  EXPECT_TRUE(has_error(r, 3, {"duplicate process name 'a'"}));
}

TEST(Deployment, UnknownParamAttributeElementAndVariableAreErrors) {
  auto r = load("misc.xml", R"(<deployment name="t" domain="1" colour="red">
  <proces name="x"/>
  <process name="p" restart="sometimes">
    <component name="cam" type="demo.FramePublisher">
      <param name="rate" value="1"/>
    </component>
    <component name="c" type="demo.FrameCounter">
      <param name="redis_port" value="${redis.port}"/>
    </component>
  </process>
</deployment>
)");
  EXPECT_TRUE(has_error(r, 1, {"unknown attribute 'colour' on <deployment>"}));
  EXPECT_TRUE(has_error(r, 2, {"unknown element <proces>", "did you mean <process>?"}));
  EXPECT_TRUE(has_error(r, 3, {"unknown restart policy 'sometimes'", "restart=\"on-failure\""}));
  EXPECT_TRUE(has_error(r, 5, {"has no parameter 'rate'", "did you mean name=\"rate_hz\"?"}));
  EXPECT_TRUE(has_error(r, 8, {"unknown variable 'redis.port'"}));
}

TEST(Deployment, MalformedXmlGivesTheParserLine) {
  auto r = load("broken.xml", "<deployment name=\"t\">\n  <process name=\"p\">\n</deployment>\n");
  ASSERT_FALSE(r.errors.empty());
  EXPECT_NE(r.errors[0].str().find("malformed XML"), std::string::npos) << r.report();
  EXPECT_GT(r.errors[0].line, 0);
}

TEST(Deployment, DomainOutOfRangeIsAnError) {
  auto r = load("domain.xml", R"(<deployment name="t" domain="999">
  <process name="p"><component name="c" type="demo.FrameCounter"/></process>
</deployment>
)");
  EXPECT_TRUE(has_error(r, 1, {"'domain' must be an integer from 0 to 232", "got '999'"}));
}

TEST(Deployment, ServiceVariablesSubstitute) {
  auto r = load("vars.xml", R"(<deployment name="t" domain="1">
  <service name="redis" type="redis-server"/>
  <process name="p"><component name="c" type="demo.FrameCounter"><param name="redis_port" value="${redis.port}"/></component></process>
</deployment>
)");
  ASSERT_TRUE(r.ok()) << r.report();
  auto vars = sm::service_vars(*r.deployment, {{"redis", 6390}});
  std::string unknown;
  EXPECT_EQ(sm::substitute("${redis.host}:${redis.port}", vars, &unknown), "127.0.0.1:6390");
  EXPECT_FALSE(sm::substitute("${nope}", vars, &unknown).has_value());
  EXPECT_EQ(unknown, "nope");
}

}  // namespace

// A component type with a required parameter, for the missing-param test.
namespace sm::test {
class NeedsPort : public Component {
 public:
  explicit NeedsPort(Context ctx) : Component(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "test.NeedsPort", "test type with a required param", {ParamSpec::Required("port", ParamType::Int, "", "a TCP port")}};
    return i;
  }
};
SM_REGISTER_COMPONENT(NeedsPort)
}  // namespace sm::test

TEST(Deployment, ArgumentsHaveDefaultsOverridesAndServiceVariables) {
  const std::string xml = R"(<deployment name="a" domain="3">
  <arg name="satellite" default="CAPSTONE"/>
  <arg name="url" default="${vlm.url}/v1" doc="where the model is"/>
  <service name="vlm" type="exec" command="prog --port ${port}"/>
  <process name="p"><component name="k" type="knowledge.Knowledge"><param name="satellite" value="${arg.satellite}"/></component></process>
</deployment>)";
  const std::string file = sm::test::write_temp_file("args.xml", xml);
  auto r = sm::load_deployment(file, sm::Registry::instance());
  ASSERT_TRUE(r.ok()) << r.report();
  auto vars = sm::service_vars(*r.deployment, {{"vlm", 4321}});
  EXPECT_EQ(vars["arg.satellite"], "CAPSTONE");
  EXPECT_EQ(vars["arg.url"], "http://127.0.0.1:4321/v1") << "a default may use service variables";
  auto o = sm::load_deployment(file, sm::Registry::instance(), {{"satellite", "IBEX"}});
  ASSERT_TRUE(o.ok()) << o.report();
  EXPECT_EQ(sm::service_vars(*o.deployment, {})["arg.satellite"], "IBEX");
  auto bad = sm::load_deployment(file, sm::Registry::instance(), {{"satelite", "IBEX"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.report().find("unknown argument 'satelite'"), std::string::npos) << bad.report();
  EXPECT_NE(bad.report().find("did you mean 'satellite'?"), std::string::npos) << bad.report();
}

TEST(Deployment, ShippedEpisodeDeploymentIsValid) {
  auto r = sm::load_deployment(sm::test::source_dir() + "/deployment/episode.xml", sm::Registry::instance());
  ASSERT_TRUE(r.ok()) << r.report();
  EXPECT_GE(r.deployment->args.size(), 10u);
}

// <defaults>: a deployment-wide value goes to every component that declares the param, unless the
// component sets it; a default nobody takes, or one that is invalid for a taker, is an error.
TEST(Deployment, DefaultsStateAValueOnceForEveryComponentThatTakesIt) {
  const std::string xml = R"(<deployment name="a" domain="3">
  <arg name="satellite" default="IBEX"/>
  <defaults>
    <param name="satellite" value="${arg.satellite}"/>
    <param name="episode_dir" value="/tmp/ep"/>
  </defaults>
  <process name="p">
    <component name="k" type="knowledge.Knowledge"/>
    <component name="r" type="referee.Referee"><param name="satellite" value="CAPSTONE"/></component>
    <component name="m" type="memory.Memory"/>
  </process>
</deployment>)";
  auto r = sm::load_deployment(sm::test::write_temp_file("defaults.xml", xml), sm::Registry::instance());
  ASSERT_TRUE(r.ok()) << r.report();
  const auto& comps = r.deployment->processes[0].components;
  EXPECT_EQ(comps[0].params.at("satellite"), "${arg.satellite}") << "knowledge takes the default";
  EXPECT_EQ(comps[1].params.at("satellite"), "CAPSTONE") << "a component's own value wins";
  EXPECT_EQ(comps[1].params.at("episode_dir"), "/tmp/ep");
  EXPECT_EQ(comps[2].params.at("episode_dir"), "/tmp/ep");
  EXPECT_FALSE(comps[0].params.count("episode_dir")) << "knowledge has no such param";
  EXPECT_FALSE(comps[2].params.count("satellite"));

  const std::string nobody = R"(<deployment name="a" domain="3">
  <defaults><param name="satelite" value="IBEX"/></defaults>
  <process name="p"><component name="k" type="knowledge.Knowledge"/></process>
</deployment>)";
  auto bad = sm::load_deployment(sm::test::write_temp_file("defaults-typo.xml", nobody), sm::Registry::instance());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.report().find("defaults-typo.xml:2: error: no component in this deployment has a parameter 'satelite'"), std::string::npos)
      << bad.report();

  const std::string invalid = R"(<deployment name="a" domain="3">
  <defaults><param name="max_steps" value="many"/></defaults>
  <process name="p"><component name="agent" type="agent.Agent"/></process>
</deployment>)";
  auto inv = sm::load_deployment(sm::test::write_temp_file("defaults-bad.xml", invalid), sm::Registry::instance());
  ASSERT_FALSE(inv.ok());
  EXPECT_NE(inv.report().find("defaults-bad.xml:2: error: parameter 'max_steps' of 'agent' (from <defaults>)"), std::string::npos)
      << inv.report();
}

// The episode deployment states the model, its endpoint, the satellite and the episode folder once.
TEST(Deployment, TheEpisodeDeploymentStatesEachSharedValueOnce) {
  std::ifstream in(sm::test::source_dir() + "/deployment/episode.xml");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  for (const char* ref :
       {"${arg.model}", "${arg.vlm_url}", "${arg.episode_dir}\"", "${arg.delta_v_budget}", "${arg.observation_timeout}"}) {
    std::size_t n = 0;
    for (auto p = text.find(ref); p != std::string::npos; p = text.find(ref, p + 1)) ++n;
    EXPECT_EQ(n, 1u) << ref << " is referenced " << n << " times";
  }
  auto r = sm::load_deployment(sm::test::source_dir() + "/deployment/episode.xml", sm::Registry::instance());
  ASSERT_TRUE(r.ok()) << r.report();
  for (const auto& p : r.deployment->processes)
    for (const auto& c : p.components)
      if (c.type == "health.Monitor") EXPECT_FALSE(c.params.count("watch")) << "health watches the whole deployment by default";
}

// extends: the base's system, then the extending file's changes (replace by name, omit, add).
TEST(Deployment, AFileThatExtendsAnotherReplacesOmitsAndAddsByName) {
  sm::test::write_temp_file("ext/base.xml", R"(<deployment name="base" domain="3">
  <arg name="rate" default="5" doc="frames per second"/>
  <service name="redis" type="redis-server"/>
  <service name="extra" type="exec" command="/bin/true" ready="none"/>
  <process name="sensors">
    <component name="camera" type="demo.FramePublisher"><param name="rate_hz" value="${arg.rate}"/></component>
  </process>
  <process name="gone">
    <component name="camera2" type="demo.FramePublisher"/>
  </process>
</deployment>
)");
  const std::string child = sm::test::write_temp_file("ext/child.xml", R"(<deployment name="child" domain="4" extends="base.xml">
  <omit service="redis"/>
  <omit process="gone"/>
  <arg name="rate" default="7"/>
  <arg name="more" default="x" doc="a new one"/>
  <process name="more">
    <component name="camera3" type="demo.FramePublisher"/>
  </process>
</deployment>
)");
  auto r = sm::load_deployment(child, sm::Registry::instance());
  ASSERT_TRUE(r.ok()) << r.report();
  const auto& d = *r.deployment;
  EXPECT_EQ(d.name, "child");
  EXPECT_EQ(d.domain_id, 4);
  ASSERT_EQ(d.services.size(), 1u);
  EXPECT_EQ(d.services[0].name, "extra");
  ASSERT_EQ(d.processes.size(), 2u);
  EXPECT_EQ(d.processes[0].name, "sensors");
  EXPECT_EQ(d.processes[1].name, "more");
  ASSERT_EQ(d.args.size(), 2u);
  EXPECT_EQ(d.args[0].value, "7") << "the extending file's default replaces the base's";
  EXPECT_EQ(d.args[0].doc, "frames per second") << "and keeps its doc when it gives none";
}

TEST(Deployment, ExtendsErrorsNameTheFileAndLine) {
  auto missing = load("ext2/missing.xml", R"(<deployment name="c" domain="1" extends="nowhere.xml">
  <process name="p"><component name="cam" type="demo.FramePublisher"/></process>
</deployment>
)");
  EXPECT_TRUE(has_error(missing, 1, {"missing.xml", "nowhere.xml", "cannot read"}));
  sm::test::write_temp_file("ext3/base.xml", R"(<deployment name="b" domain="1">
  <process name="p"><component name="cam" type="demo.FramePublisher"/></process>
</deployment>
)");
  auto bad = load("ext3/child.xml", R"(<deployment name="c" domain="1" extends="base.xml">
  <omit service="nope"/>
</deployment>
)");
  EXPECT_TRUE(has_error(bad, 2, {"child.xml", "no service 'nope'"}));
  auto omit_alone = load("ext4/plain.xml", R"(<deployment name="c" domain="1">
  <omit process="p"/>
  <process name="p"><component name="cam" type="demo.FramePublisher"/></process>
</deployment>
)");
  EXPECT_TRUE(has_error(omit_alone, 2, {"<omit>", "only in a file that extends another"}));
  // a loop: a extends b extends a
  sm::test::write_temp_file("ext5/a.xml", R"(<deployment name="a" domain="1" extends="b.xml"/>)");
  const std::string b = sm::test::write_temp_file("ext5/b.xml", R"(<deployment name="b" domain="1" extends="a.xml"/>)");
  auto loop = sm::load_deployment(b, sm::Registry::instance());
  EXPECT_FALSE(loop.ok());
  EXPECT_NE(loop.report().find("more than 4 levels"), std::string::npos) << loop.report();
}

TEST(Deployment, TheExternalBackendAndLabDeploymentsStartNoSimulatorAndTakeTheRedisAddress) {
  for (const char* f : {"ue5.xml", "threejs.xml", "lab.xml"}) {
    auto r = sm::load_deployment(sm::test::source_dir() + "/deployment/" + f, sm::Registry::instance(),
                                 {{"redis_host", "10.1.2.3"},
                                  {"redis_port", "6380"},
                                  {"redis_password_file", "/etc/spacemind/redis.pw"},
                                  {"key_prefix", "agv_test:"}});
    ASSERT_TRUE(r.ok()) << f << "\n" << r.report();
    const auto& d = *r.deployment;
    for (const auto& s : d.services) EXPECT_TRUE(s.name != "redis" && s.name != "sim") << f << " starts " << s.name;
    const sm::ComponentDecl* gw = nullptr;
    for (const auto& p : d.processes)
      for (const auto& c : p.components)
        if (c.type == "gateway.Redis") gw = &c;
    ASSERT_NE(gw, nullptr) << f;
    auto vars = sm::service_vars(d, {});
    auto value = [&](const std::string& n) { return *sm::substitute(gw->params.at(n), vars, nullptr); };
    EXPECT_EQ(value("redis_host"), "10.1.2.3") << f;
    EXPECT_EQ(value("redis_port"), "6380") << f;
    EXPECT_EQ(value("redis_password_file"), "/etc/spacemind/redis.pw") << f;
    EXPECT_EQ(value("key_prefix"), "agv_test:") << f;
  }
  auto ros2 = sm::load_deployment(sm::test::source_dir() + "/deployment/lab-ros2.xml", sm::Registry::instance());
  ASSERT_TRUE(ros2.ok()) << ros2.report();
  bool redis_gateway = false, ros_gateway = false;
  for (const auto& p : ros2.deployment->processes)
    for (const auto& c : p.components) redis_gateway |= c.type == "gateway.Redis", ros_gateway |= c.type == "gateway.Ros2";
  EXPECT_TRUE(ros_gateway && !redis_gateway) << "lab-ros2.xml replaces the Redis gateway";
  EXPECT_TRUE(ros2.deployment->services.size() == 1 && ros2.deployment->services[0].name == "vlm") << "no redis-server, no simulator";
  auto lab = sm::load_deployment(sm::test::source_dir() + "/deployment/lab-emulator.xml", sm::Registry::instance());
  ASSERT_TRUE(lab.ok()) << lab.report();
  std::set<std::string> services;
  for (const auto& s : lab.deployment->services) services.insert(s.name);
  EXPECT_TRUE(services.count("redis") && services.count("sim")) << "the rehearsal brings its emulator";
}

// The frame of latest_lidar_data is stated once per deployment and reaches both ends: the lab's
// bridge (and its emulator) write REP-103, the simulators the body frame. A gateway told the wrong
// frame hands control's keep-out the mirror image of the room.
TEST(Deployment, EachDeploymentStatesItsBackendsLidarFrameToTheGatewayAndTheSimulator) {
  const std::map<std::string, std::string> expected = {
      {"episode.xml", "body"}, {"ue5.xml", "body"}, {"threejs.xml", "body"}, {"lab.xml", "rep103"}, {"lab-emulator.xml", "rep103"}};
  for (const auto& [f, frame] : expected) {
    auto r = sm::load_deployment(sm::test::source_dir() + "/deployment/" + f, sm::Registry::instance());
    ASSERT_TRUE(r.ok()) << f << "\n" << r.report();
    const auto& d = *r.deployment;
    auto vars = sm::service_vars(d, {});
    bool seen = false;
    for (const auto& p : d.processes)
      for (const auto& c : p.components)
        if (c.type == "gateway.Redis") {
          seen = true;
          ASSERT_TRUE(c.params.count("lidar_frame")) << f;
          EXPECT_EQ(*sm::substitute(c.params.at("lidar_frame"), vars, nullptr), frame) << f;
        }
    EXPECT_TRUE(seen) << f;
    for (const auto& s : d.services)
      if (s.name == "sim") {
        auto at = std::find(s.command.begin(), s.command.end(), "--lidar-frame");
        ASSERT_TRUE(at != s.command.end() && at + 1 != s.command.end()) << f << ": the simulator is told its frame";
        EXPECT_EQ(*sm::substitute(*(at + 1), vars, nullptr), frame) << f;
      }
  }
}

// The programs that drive a deployment find its components by role (ComponentInfo::roles), never by
// instance name: every episode deployment has one component that starts episodes, one that judges,
// one that commands motion, and a backend bridge; the simulated ones a component that resets the
// scene (warm episodes). lab-ros2.xml has no gateway_redis: run --console waited for one by name.
TEST(Deployment, EveryEpisodeDeploymentHasTheRolesTheProgramsDriveItBy) {
  const auto& reg = sm::Registry::instance();
  for (const char* f : {"episode.xml", "ue5.xml", "threejs.xml", "lab.xml", "lab-emulator.xml", "lab-ros2.xml"}) {
    auto r = sm::load_deployment(sm::test::source_dir() + "/deployment/" + f, reg);
    ASSERT_TRUE(r.ok()) << f << "\n" << r.report();
    std::map<std::string, int> held;
    for (const auto& p : r.deployment->processes)
      for (const auto& c : p.components)
        for (const auto& role : reg.find(c.type)->info.roles) ++held[role];
    EXPECT_EQ(held[sm::roles::kStartsEpisodes], 1) << f;
    EXPECT_EQ(held[sm::roles::kJudges], 1) << f;
    EXPECT_EQ(held[sm::roles::kCommandsMotion], 1) << f;
    EXPECT_EQ(held[sm::roles::kHoldsMemory], 1) << f;
    EXPECT_EQ(held[sm::roles::kServesTools], 1) << f;
    EXPECT_GE(held[sm::roles::kBackendBridge], 1) << f;
    EXPECT_EQ(held[sm::roles::kResetsScene], std::string(f) == "lab-ros2.xml" ? 0 : 1) << f;
  }
}

// ---------------------------------------------------------------- hosts (deployment_hosts.cpp)

namespace {
// Three hosts as issue 27 splits them: the flight computer, the simulator PC (Redis, sm-sim, the
// gateway) and the ground station.
const char* kThreeHosts = R"(<deployment name="split" domain="3" transport="tuned" security="none">
  <host name="flight" address="10.77.0.1"/>
  <host name="io" address="10.77.0.2"/>
  <host name="ground" address="10.77.0.3"/>
  <service name="redis" type="redis-server" host="io" port="6379" password-env="SM_TEST_REDIS_PW"/>
  <service name="vlm" type="exec" host="flight" command="/bin/true --port ${port}"/>
  <process name="io" host="io">
    <component name="counter" type="demo.FrameCounter">
      <param name="redis_port" value="${redis.port}"/>
      <param name="redis_host" value="${redis.host}"/>
    </component>
  </process>
  <process name="flight" host="flight">
    <component name="camera" type="demo.FramePublisher"/>
  </process>
</deployment>
)";
}  // namespace

TEST(DeploymentHosts, AMapOfThreeHostsLoadsAndEachHostSeesTheOthersServicesAtTheirAddress) {
  auto r = load("hosts3.xml", kThreeHosts);
  ASSERT_TRUE(r.ok()) << r.report();
  const auto& d = *r.deployment;
  ASSERT_EQ(d.hosts.size(), 3u);
  EXPECT_EQ(d.process("io")->host, "io");
  EXPECT_EQ(d.discovery, "peers");
  // from the flight computer, Redis is on the io host; on the io host itself, on loopback
  auto from_flight = sm::service_vars(d, {}, "/bin", "flight");
  EXPECT_EQ(from_flight["redis.host"], "10.77.0.2");
  EXPECT_EQ(from_flight["redis.port"], "6379");
  EXPECT_EQ(from_flight["host.address"], "10.77.0.1");
  EXPECT_EQ(from_flight["redis.password_env"], "SM_TEST_REDIS_PW");
  auto from_io = sm::service_vars(d, {}, "/bin", "io");
  EXPECT_EQ(from_io["redis.host"], "127.0.0.1");
  EXPECT_EQ(from_io["host.name"], "io");
  const std::string map = sm::describe_hosts(d);
  EXPECT_NE(map.find("io (10.77.0.2): services redis; processes io"), std::string::npos) << map;
  EXPECT_NE(map.find("ground (10.77.0.3): no process"), std::string::npos) << map;
}

TEST(DeploymentHosts, EachRuleOfTheHostMapIsAnErrorWithItsLineAndFix) {
  // a process with no host, an unknown host, a duplicate address, loopback between hosts
  auto r = load("hosts-bad.xml", R"(<deployment name="bad" domain="3" transport="loopback">
  <host name="flight" address="10.77.0.1"/>
  <host name="io" address="10.77.0.1"/>
  <host name="lab" address="127.0.0.1"/>
  <process name="a">
    <component name="camera" type="demo.FramePublisher"/>
  </process>
  <process name="b" host="fligth">
    <component name="counter" type="demo.FrameCounter"/>
  </process>
</deployment>
)");
  EXPECT_TRUE(has_error(r, 1, {"transport \"loopback\" cannot reach other hosts", "transport=\"tuned\""}));
  // across hosts, secure is the default: the file must name its PKI folder, or say it runs open
  EXPECT_TRUE(has_error(r, 1, {"a deployment across hosts is secured by default", "security=\"pki\"", "security=\"none\""}));
  EXPECT_TRUE(has_error(r, 3, {"hosts 'flight' and 'io' have the same address 10.77.0.1"}));
  EXPECT_TRUE(has_error(r, 4, {"a loopback address (127.0.0.1) cannot be reached from the other hosts"}));
  EXPECT_TRUE(has_error(r, 5, {"process 'a' names no host", "host=\"flight\""}));
  EXPECT_TRUE(has_error(r, 8, {"unknown host 'fligth'", "did you mean host=\"flight\"?"}));
  // a host attribute without any <host>
  auto lone = load("hosts-lone.xml", R"(<deployment name="lone" domain="3">
  <process name="a" host="flight">
    <component name="camera" type="demo.FramePublisher"/>
  </process>
</deployment>
)");
  EXPECT_TRUE(has_error(lone, 2, {"names host 'flight' but the deployment declares no <host>"}));
}

TEST(DeploymentHosts, AServiceAnotherHostUsesNeedsAFixedPortAndARedisAPassword) {
  auto r = load("hosts-ports.xml", R"(<deployment name="ports" domain="3" transport="tuned" security="none">
  <host name="flight" address="10.77.0.1"/>
  <host name="io" address="10.77.0.2"/>
  <arg name="redis_at" default="${redis.host}"/>
  <service name="redis" type="redis-server" host="io"/>
  <process name="flight" host="flight">
    <component name="counter" type="demo.FrameCounter">
      <param name="redis_host" value="${arg.redis_at}"/>
    </component>
  </process>
</deployment>
)");
  EXPECT_TRUE(
      has_error(r, 5, {"service 'redis' on host io has an automatic port, which host flight (that uses it) cannot know", "port=\"6379\""}));
  EXPECT_TRUE(has_error(r, 5, {"a Redis open to the network needs a password", "password-file="}));
  // the same Redis used on its own host only: neither is needed
  auto local = load("hosts-local.xml", R"(<deployment name="ports" domain="3" transport="tuned" security="none">
  <host name="flight" address="10.77.0.1"/>
  <host name="io" address="10.77.0.2"/>
  <service name="redis" type="redis-server" host="io"/>
  <process name="io" host="io">
    <component name="counter" type="demo.FrameCounter">
      <param name="redis_port" value="${redis.port}"/>
    </component>
  </process>
</deployment>
)");
  EXPECT_TRUE(local.ok()) << local.report();
  auto pw = load("hosts-pw.xml", R"(<deployment name="pw" domain="3">
  <service name="vlm" type="exec" command="/bin/true" password-file="/etc/pw"/>
  <process name="a"><component name="camera" type="demo.FramePublisher"/></process>
</deployment>
)");
  EXPECT_TRUE(has_error(pw, 2, {"password-file and password-env are for a redis-server service"}));
}
