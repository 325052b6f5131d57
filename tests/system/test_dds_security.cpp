// DDS Security (issue 27 item 2): `spacemind pki` makes a CA, identities and signed permissions per
// role derived from the components' ports; a secured deployment's participants (Fast DDS) and the
// ground (Cyclone DDS) authenticate each other; a participant without an identity of the CA gets
// nothing and is refused in the logs; a valid identity without the rights cannot even create the
// writer; a revoked identity cannot join; and the Fast DDS 2.9 -> Cyclone 0.10 handshake that fails
// upstream is shown, with the vendor's message, beside the ordering that avoids it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "dds_security.hpp"
#include "spacemind/pki/pki.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

int run(const std::vector<std::string>& argv, std::string* out = nullptr, const std::map<std::string, std::string>& env = {}) {
  sm::test::Subprocess p(argv, env);
  const int rc = p.wait_exit(60s);
  if (out) *out = p.output();
  return rc;
}

std::string cyclone_uri() { return "file://" + sm::test::profiles_dir() + "/cyclonedds_loopback.xml"; }

class SecurityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sm::test::use_loopback_transport();
    domain_ = sm::test::unique_domain();
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = sm::test::temp_dir() + "/" + name;
    fs::create_directories(dir_);
    pki_ = dir_ + "/pki";
    deployment_ = sm::test::write_temp_file(name + "/demo.xml",
                                            R"(<deployment name="secure_demo" domain="1" transport="loopback" security="pki">
  <process name="sensors">
    <component name="camera" type="demo.FramePublisher">
      <param name="width" value="16"/><param name="height" value="16"/><param name="rate_hz" value="5"/>
    </component>
  </process>
  <process name="counting">
    <component name="counter" type="demo.FrameCounter"/>
  </process>
</deployment>
)");
    std::string out;
    ASSERT_EQ(run({sm::test::spacemind_exe(), "pki", "init", pki_}, &out), 0) << out;
    ASSERT_EQ(run({sm::test::spacemind_exe(), "pki", "issue", pki_, "--deployment", deployment_}, &out), 0) << out;
  }
  std::unique_ptr<sm::test::Subprocess> launch() {
    return std::make_unique<sm::test::Subprocess>(
        std::vector<std::string>{sm::test::spacemind_exe(), "launch", deployment_, "--domain", std::to_string(domain_)});
  }
  std::map<std::string, std::string> as(const std::string& role) {
    return {{"SPACEMIND_SECURITY_DIR", pki_}, {"SPACEMIND_SECURITY_ROLE", role}};
  }
  json intrude(const std::map<std::string, std::string>& env, double seconds = 4) {
    std::string out;
    run({sm::test::binary_dir() + "/bin/sm-intruder", "--domain", std::to_string(domain_), "--seconds", std::to_string(seconds)}, &out,
        env);
    const auto brace = out.rfind("\n{");
    return json::parse(brace == std::string::npos ? out : out.substr(brace + 1), nullptr, false);
  }
  int domain_ = 0;
  std::string dir_, pki_, deployment_;
};

TEST(Pki, EachRoleMayWriteOnlyWhatItsComponentsDeclareAndEverythingVerifiesAgainstTheCa) {
  const std::string pki = sm::test::temp_dir() + "/pki-roles";
  std::string out;
  ASSERT_EQ(run({sm::test::spacemind_exe(), "pki", "init", pki}, &out), 0) << out;
  ASSERT_EQ(run({sm::test::spacemind_exe(), "pki", "issue", pki, "--deployment", sm::test::source_dir() + "/deployment/episode.xml"}, &out),
            0)
      << out;
  auto permissions = [&](const std::string& role) {
    std::string text, err;
    EXPECT_TRUE(sm::pki::verify_document(pki + "/ca.pem", pki + "/permissions/" + role + ".p7s", &text, &err)) << role << ": " << err;
    return text;
  };
  auto publishes = [&](const std::string& role, const std::string& topic) {
    const std::string t = permissions(role);
    const auto pub = t.find("<publish>"), sub = t.find("<subscribe>");
    const auto at = t.find("<topic>" + topic + "</topic>", pub);
    return pub != std::string::npos && at != std::string::npos && (sub == std::string::npos || at < sub);
  };
  // only the process that hosts control writes motion commands; only the gateway's writes images
  EXPECT_TRUE(publishes("flight", "sm/cmd/pose_change"));
  for (const char* role : {"agent", "io", "referee", "health", "ground", "operator"})
    EXPECT_FALSE(publishes(role, "sm/cmd/pose_change")) << role;
  EXPECT_TRUE(publishes("io", "sm/sensor/image"));
  for (const char* role : {"agent", "flight", "referee"}) EXPECT_FALSE(publishes(role, "sm/sensor/image")) << role;
  // commands: the ground's and the operator's identities send them
  EXPECT_TRUE(publishes("ground", "sm/hk/command/request"));
  EXPECT_TRUE(publishes("operator", "sm/hk/command/request"));
  EXPECT_FALSE(publishes("launcher", "sm/hk/command/request"));
  std::string gov, err;
  ASSERT_TRUE(sm::pki::verify_document(pki + "/ca.pem", pki + "/governance.p7s", &gov, &err)) << err;
  EXPECT_NE(gov.find("<allow_unauthenticated_participants>false</allow_unauthenticated_participants>"), std::string::npos);
  EXPECT_NE(gov.find("<data_protection_kind>ENCRYPT</data_protection_kind>"), std::string::npos);
  // a document signed by another CA does not verify against ours
  const std::string rogue = sm::test::temp_dir() + "/pki-rogue";
  ASSERT_EQ(run({sm::test::spacemind_exe(), "pki", "init", rogue}, &out), 0) << out;
  EXPECT_FALSE(sm::pki::verify_document(pki + "/ca.pem", rogue + "/governance.p7s", nullptr, &err));
  // keys are private; the ground's identity begins every handshake (16 zero bits of its subject hash)
  EXPECT_EQ(fs::status(pki + "/ca.key").permissions() & (fs::perms::group_all | fs::perms::others_all), fs::perms::none);
  EXPECT_EQ(fs::status(pki + "/identities/flight.key").permissions() & (fs::perms::group_all | fs::perms::others_all), fs::perms::none);
  long serial = 0;
  std::string subject;
  ASSERT_TRUE(sm::pki::read_certificate(pki + "/identities/ground.pem", &serial, &subject, &err)) << err;
  const std::string cn = subject.substr(subject.find("CN=") + 3);
  EXPECT_EQ(sm::pki::subject_hash_hex(cn, "SpaceMind").substr(0, 4), "0000") << subject;
}

TEST_F(SecurityTest, TheSecuredDeploymentWorksAndNoParticipantWithoutAnIdentityGetsAnything) {
  auto l = launch();
  ASSERT_TRUE(l->wait_for_output("frames received", 60s)) << l->output();
  std::string out;
  EXPECT_EQ(run({sm::test::spacemind_exe(), "command", "--domain", std::to_string(domain_), "--target", "camera", "--name", "noop"}, &out,
                as("operator")),
            0)
      << out;
  EXPECT_NE(out.find("camera ACCEPTED"), std::string::npos) << out;
  // no identity: it joins its own side of the domain, and nothing answers, matches or arrives
  const json open = intrude({{"SPACEMIND_SECURITY_DIR", ""}});
  ASSERT_TRUE(open.is_object()) << open;
  EXPECT_TRUE(open.value("joined", false));
  EXPECT_GT(open.value("motions_written", 0), 0);
  EXPECT_EQ(open.value("motion_readers_matched", -1), 0);
  EXPECT_EQ(open.value("images_received", -1), 0);
  EXPECT_EQ(open.value("command_acks", -1), 0) << "a shutdown from a participant without identity was answered";
  EXPECT_TRUE(l->wait_for_output("DDS Security refused participant", 10s)) << "the refusal is not in the logs:\n" << l->output();
  // a valid identity of the CA without the rights: the writer and reader are refused where they are made
  ASSERT_EQ(run({sm::test::spacemind_exe(), "pki", "issue", pki_, "intruder"}, &out), 0) << out;
  const json observer = intrude(as("intruder"), 2);
  ASSERT_TRUE(observer.is_object()) << observer;
  EXPECT_TRUE(observer.contains("motion_writer_error")) << observer;
  EXPECT_TRUE(observer.contains("image_reader_error")) << observer;
  EXPECT_TRUE(observer.contains("command_client_error")) << observer;
  EXPECT_EQ(observer.value("command_acks", -1), 0);
  // and the deployment still runs: nothing shut it down
  EXPECT_TRUE(l->running());
  l->signal(SIGINT);
  EXPECT_EQ(l->wait_exit(30s), 0) << l->output();
}

TEST_F(SecurityTest, ARevokedIdentityCanNoLongerCommand) {
  auto l = launch();
  ASSERT_TRUE(l->wait_for_output("frames received", 60s)) << l->output();
  std::string out;
  ASSERT_EQ(run({sm::test::spacemind_exe(), "pki", "revoke", pki_, "operator"}, &out), 0) << out;
  EXPECT_NE(run({sm::test::spacemind_exe(), "command", "--domain", std::to_string(domain_), "--target", "camera", "--name", "noop",
                 "--timeout", "3"},
                &out, as("operator")),
            0)
      << "a revoked identity was answered:\n"
      << out;
  EXPECT_EQ(out.find("ACCEPTED"), std::string::npos) << out;
  l->signal(SIGINT);
  EXPECT_EQ(l->wait_exit(30s), 0) << l->output();
}

// Fast DDS 2.9 and Cyclone DDS 0.10 authenticate each other when Cyclone begins the handshake (it
// proposes ECDH); when Fast DDS begins (its subject hash is the smaller), it proposes DH+MODP-2048-256
// and Cyclone cannot read its public key. The ground's identity is made to begin every handshake;
// one made to begin none shows the upstream failure with Cyclone's own message.
TEST_F(SecurityTest, TheCycloneGroundHearsEveryFastDdsProcessAndTheFailingHandshakeOrderIsShown) {
  auto l = launch();
  ASSERT_TRUE(l->wait_for_output("frames received", 60s)) << l->output();
  std::map<std::string, std::string> env = as("ground");
  env["CYCLONEDDS_URI"] = cyclone_uri();
  for (const char* source : {"camera", "counter"}) {
    std::string out;
    EXPECT_EQ(run({sm::test::binary_dir() + "/bin/sm-ground-listen", "--domain", std::to_string(domain_), "--count", "2", "--source",
                   source, "--timeout", "20"},
                  &out, env),
              0)
        << "the secured ground never heard " << source << ":\n"
        << out;
  }
  // an identity whose subject hashes above every process's: each Fast DDS process begins, each fails
  std::string late;
  for (int n = 0; late.empty(); ++n)
    if (sm::pki::subject_hash_hex("late-" + std::to_string(n), "SpaceMind").compare(0, 2, "ff") == 0) late = "late-" + std::to_string(n);
  // the ground's rights, its subject left as it hashes (what pki issue does not make, on purpose)
  std::string out, err;
  ASSERT_TRUE(sm::pki::issue_identity(pki_ + "/ca.key", pki_ + "/ca.pem", late, "SpaceMind", 900, 30, pki_ + "/identities/" + late + ".key",
                                      pki_ + "/identities/" + late + ".pem", &err))
      << err;
  sm::security::Role rights = sm::security::fixed_role("ground");
  rights.name = late;
  ASSERT_TRUE(sm::pki::sign_document(pki_ + "/ca.key", pki_ + "/ca.pem",
                                     sm::security::permissions_xml(rights, sm::pki::subject_name(late, "SpaceMind"), 30),
                                     pki_ + "/permissions/" + late + ".p7s", &err))
      << err;
  env = as(late);
  env["CYCLONEDDS_URI"] = cyclone_uri();
  EXPECT_NE(run({sm::test::binary_dir() + "/bin/sm-ground-listen", "--domain", std::to_string(domain_), "--count", "1", "--timeout", "8"},
                &out, env),
            0)
      << out;
  EXPECT_NE(out.find("Failed to convert octet sequence to ASN1 integer"), std::string::npos) << out;
  l->signal(SIGINT);
  EXPECT_EQ(l->wait_exit(30s), 0) << l->output();
}

}  // namespace
