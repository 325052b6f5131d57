// Command-line options (libs/cli): declared once, typed like component params; a typed value is
// checked when parsed, its default applies when it is not given, and the usage is made from the
// declarations (ranges, units, defaults). Plain parsing in the test process.
#include <gtest/gtest.h>

#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "spacemind/cli.hpp"

namespace cli = sm::cli;

namespace {

// argv from words (the program name first, as main gets it)
struct Argv {
  std::vector<std::string> words;
  std::vector<char*> ptrs;
  explicit Argv(std::vector<std::string> w) : words(std::move(w)) {
    for (auto& s : words) ptrs.push_back(s.data());
  }
  int argc() const { return static_cast<int>(ptrs.size()); }
  char** argv() { return ptrs.data(); }
};

const std::vector<cli::Option>& options() {
  static const std::vector<cli::Option> o = {cli::Option::Int("jobs", "N", "episodes at once", 1, 64, 1),
                                             cli::Option::Number("timeout", "S", "longest wait", 0.5, 3600, std::nullopt, "s"),
                                             cli::Option::Choice("executor", {"local", "slurm"}, "where", "local"),
                                             cli::Option::Flag("cold", "a deployment per episode"),
                                             cli::Option::Text("out", "DIR", "folder"),
                                             {"set", "K=V", "an arg", true}};
  return o;
}

cli::Parsed parse(std::vector<std::string> words) {
  words.insert(words.begin(), "prog");
  Argv a(std::move(words));
  return cli::parse(a.argc(), a.argv(), 1, options(), 1);
}

}  // namespace

TEST(CliOptions, TypedValuesAreReadAsNumbersAndDefaultsApplyWhenNotGiven) {
  auto p = parse({"--jobs", "8", "--timeout=2.5", "--cold", "--set", "a=1", "--set", "b=2", "campaign.yaml"});
  ASSERT_TRUE(p.error.empty()) << p.error;
  EXPECT_EQ(p.integer("jobs"), 8);
  EXPECT_DOUBLE_EQ(p.number("timeout"), 2.5);
  EXPECT_TRUE(p.has("cold"));
  EXPECT_EQ(p.options.count("set"), 2u);
  EXPECT_EQ(p.positional, std::vector<std::string>{"campaign.yaml"});
  p = parse({});
  ASSERT_TRUE(p.error.empty()) << p.error;
  EXPECT_EQ(p.integer("jobs", 99), 1) << "the declared default, not the fallback";
  EXPECT_DOUBLE_EQ(p.number("timeout", 7), 7) << "no declared default: the caller's fallback";
  EXPECT_FALSE(p.has("jobs")) << "a default is not an option the user gave";
  EXPECT_EQ(p.get("executor", "local"), "local");
}

TEST(CliOptions, AValueOutOfRangeOrOfTheWrongTypeIsRefusedNamingTheOptionAndTheRange) {
  auto p = parse({"--jobs", "0"});
  EXPECT_NE(p.error.find("--jobs"), std::string::npos) << p.error;
  EXPECT_NE(p.error.find("between 1 and 64"), std::string::npos) << p.error;
  p = parse({"--jobs", "4x"});
  EXPECT_NE(p.error.find("integer"), std::string::npos) << p.error;
  p = parse({"--timeout", "fast"});
  EXPECT_NE(p.error.find("--timeout"), std::string::npos) << p.error;
  p = parse({"--executor", "kubernetes"});
  EXPECT_NE(p.error.find("local, slurm"), std::string::npos) << p.error;
}

TEST(CliOptions, UnknownOptionsAreRefusedWithTheNearestAndFlagsTakeNoValue) {
  auto p = parse({"--job", "2"});
  EXPECT_NE(p.error.find("did you mean --jobs"), std::string::npos) << p.error;
  p = parse({"--cold=yes"});
  EXPECT_NE(p.error.find("takes no value"), std::string::npos) << p.error;
  p = parse({"--jobs", "2", "--jobs", "3"});
  EXPECT_NE(p.error.find("given twice"), std::string::npos) << p.error;
  p = parse({"a", "b"});
  EXPECT_NE(p.error.find("unexpected argument 'b'"), std::string::npos) << p.error;
}

TEST(CliOptions, TheUsageIsMadeFromTheDeclarationsWithRangesUnitsAndDefaults) {
  const std::string u = cli::usage("prog", options(), "FILE");
  EXPECT_NE(u.find("usage: prog FILE [--jobs N]"), std::string::npos) << u;
  EXPECT_NE(u.find("(integer 1 to 64, default 1)"), std::string::npos) << u;
  EXPECT_NE(u.find("(number 0.5 to 3600 s)"), std::string::npos) << u;
  EXPECT_NE(u.find("--executor local|slurm"), std::string::npos) << u;
  EXPECT_NE(u.find("(default local)"), std::string::npos) << u;
  EXPECT_NE(u.find("[--set K=V]..."), std::string::npos) << u;
}

TEST(CliOptions, AnEnvironmentIntegerIsCheckedLikeAnOption) {
  ::setenv("SM_TEST_DOMAIN", "17", 1);
  EXPECT_EQ(cli::env_integer("SM_TEST_DOMAIN", 0, 232, 0), 17);
  ::setenv("SM_TEST_DOMAIN", "", 1);
  EXPECT_EQ(cli::env_integer("SM_TEST_DOMAIN", 0, 232, 5), 5);
  ::setenv("SM_TEST_DOMAIN", "300", 1);
  try {
    cli::env_integer("SM_TEST_DOMAIN", 0, 232, 0);
    ADD_FAILURE() << "300 is out of range";
  } catch (const std::invalid_argument& e) { EXPECT_NE(std::string(e.what()).find("$SM_TEST_DOMAIN"), std::string::npos) << e.what(); }
  ::unsetenv("SM_TEST_DOMAIN");
  EXPECT_EQ(cli::env_integer("SM_TEST_DOMAIN", 0, 232, 3), 3);
}

TEST(CliOptions, NumberOrTakesOnlyWholeNumbers) {
  EXPECT_DOUBLE_EQ(cli::number_or("1800", 1), 1800);
  EXPECT_DOUBLE_EQ(cli::number_or("2.5", 1), 2.5);
  EXPECT_DOUBLE_EQ(cli::number_or("12s", 1), 1);
  EXPECT_DOUBLE_EQ(cli::number_or("", 1), 1);
}
