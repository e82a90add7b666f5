// Unit tests of the shared command-line parser (obm/cli.hpp): what every
// program's command line is made of, and each refusal naming its option.
#include <gtest/gtest.h>

#include "obm/cli.hpp"
#include "obm/errors.hpp"

using obm::ConfigError;
using obm::cli::Parser;

namespace {

// The participant's command line, as participantMain declares it.
Parser participantLine() {
  Parser parser("pd_solver", "pd_solver check|serve SCENE [options]");
  parser.command("check", {"SCENE"}).command("serve", {"SCENE"});
  parser.choice("--role", {"nonlocal", "local"}, std::nullopt, "the side this process plays").requiredFor({"serve"});
  parser.text("--run-dir", "DIR", ".", "where outputs go");
  parser.number("--heartbeat-timeout", "S", 5.0, "seconds of silence").range(0, std::nullopt);
  parser.integer("--fault-protocol-version", "N", 0).onlyFor({"serve"});
  parser.flag("--record", "record the bus");
  return parser;
}

// The error text of parsing `arguments`, or "" when it parsed.
std::string refusal(const Parser& parser, const std::vector<std::string>& arguments) {
  try {
    parser.parse(arguments);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Cli, CommandPositionalsOptionsAndDefaults) {
  auto parsed = participantLine().parse(
      {"serve", "bar.toml", "--role", "local", "--heartbeat-timeout", "2.5", "--fault-protocol-version", "9"});
  EXPECT_FALSE(parsed.helpRequested());
  EXPECT_EQ(parsed.command(), "serve");
  ASSERT_EQ(parsed.positionalCount(), 1u);
  EXPECT_EQ(parsed.positional(0), "bar.toml");
  EXPECT_EQ(parsed.text("--role"), "local");
  EXPECT_DOUBLE_EQ(parsed.number("--heartbeat-timeout"), 2.5);
  EXPECT_EQ(parsed.integer("--fault-protocol-version"), 9);
  EXPECT_EQ(parsed.text("--run-dir"), ".");  // the default
  EXPECT_TRUE(parsed.given("--role"));
  EXPECT_FALSE(parsed.given("--run-dir"));
  EXPECT_TRUE(parsed.has("--run-dir"));
  EXPECT_FALSE(parsed.flag("--record"));
}

TEST(Cli, ArgvFormSkipsTheProgramName) {
  const char* argv[] = {"pd_solver", "check", "bar.toml", "--record"};
  auto parsed = participantLine().parse(4, argv);
  EXPECT_EQ(parsed.command(), "check");
  EXPECT_EQ(parsed.positional(0), "bar.toml");
  EXPECT_TRUE(parsed.flag("--record"));
  EXPECT_FALSE(parsed.has("--role"));  // optional for check, no default
}

TEST(Cli, RequiredOptionMissingNamesItAndItsChoices) {
  const std::string error = refusal(participantLine(), {"serve", "bar.toml"});
  EXPECT_NE(error.find("--role"), std::string::npos) << error;
  EXPECT_NE(error.find("nonlocal or local"), std::string::npos) << error;
  EXPECT_NE(error.find("usage: pd_solver"), std::string::npos) << error;
}

TEST(Cli, UnknownOptionRefused) {
  const std::string error = refusal(participantLine(), {"check", "bar.toml", "--rundir", "x"});
  EXPECT_NE(error.find("unknown option '--rundir'"), std::string::npos) << error;
}

TEST(Cli, UnknownCommandAndMissingPositionalRefused) {
  EXPECT_NE(refusal(participantLine(), {"solve", "bar.toml"}).find("unknown command 'solve'"), std::string::npos);
  EXPECT_NE(refusal(participantLine(), {"serve"}).find("missing SCENE"), std::string::npos);
  EXPECT_NE(refusal(participantLine(), {}).find("missing command"), std::string::npos);
  EXPECT_NE(refusal(participantLine(), {"check", "a.toml", "b.toml"}).find("unexpected argument 'b.toml'"),
            std::string::npos);
}

TEST(Cli, MissingValueRefused) {
  const std::string error = refusal(participantLine(), {"serve", "bar.toml", "--role", "local", "--run-dir"});
  EXPECT_NE(error.find("--run-dir needs a value"), std::string::npos) << error;
}

TEST(Cli, BadNumbersRefused) {
  for (const std::string bad : {"fast", "1.5s", "", "nan", "inf", "1e999"}) {
    const std::string error = refusal(participantLine(), {"check", "bar.toml", "--heartbeat-timeout", bad});
    EXPECT_NE(error.find("--heartbeat-timeout expects a number, got '" + bad + "'"), std::string::npos) << error;
  }
  const std::string error = refusal(participantLine(), {"serve", "b", "--role", "local", "--fault-protocol-version", "2.5"});
  EXPECT_NE(error.find("--fault-protocol-version expects an integer"), std::string::npos) << error;
}

TEST(Cli, ValueOutsideRangeOrChoicesRefused) {
  std::string error = refusal(participantLine(), {"check", "bar.toml", "--heartbeat-timeout", "-1"});
  EXPECT_NE(error.find("--heartbeat-timeout must lie in [0, inf]"), std::string::npos) << error;
  error = refusal(participantLine(), {"serve", "bar.toml", "--role", "nonlcoal"});
  EXPECT_NE(error.find("--role must be nonlocal or local, got 'nonlcoal'"), std::string::npos) << error;
}

TEST(Cli, OptionOfAnotherCommandRefused) {
  const std::string error = refusal(participantLine(), {"check", "bar.toml", "--fault-protocol-version", "3"});
  EXPECT_NE(error.find("--fault-protocol-version is not an option of 'check'"), std::string::npos) << error;
}

TEST(Cli, RepeatedOptionMustAgree) {
  auto parsed = participantLine().parse({"serve", "b", "--role", "local", "--role", "local"});
  EXPECT_EQ(parsed.text("--role"), "local");
  const std::string error = refusal(participantLine(), {"serve", "b", "--role", "local", "--role", "nonlocal"});
  EXPECT_NE(error.find("--role given twice with different values"), std::string::npos) << error;
}

TEST(Cli, HelpIsNotAnError) {
  Parser parser = participantLine();
  auto parsed = parser.parse({"serve", "--help"});  // even with the rest incomplete
  EXPECT_TRUE(parsed.helpRequested());
  const std::string usage = parser.usage();
  EXPECT_EQ(usage.rfind("usage: pd_solver check|serve SCENE", 0), 0u) << usage;
  EXPECT_NE(usage.find("--run-dir DIR"), std::string::npos) << usage;
  EXPECT_NE(usage.find("(required for serve)"), std::string::npos) << usage;
  EXPECT_TRUE(parser.parse({"-h"}).helpRequested());
}

TEST(Cli, OptionsOnlyProgram) {
  // A benchmark: no command word, options only.
  Parser parser("fe_benchmark", "fe_benchmark [options]");
  parser.number("--max-seconds", "S", 60.0).range(0, std::nullopt);
  parser.choice("--only", {"tet", "hex", "all"}, "all");
  parser.text("--output", "FILE", "");
  auto parsed = parser.parse({"--only", "hex"});
  EXPECT_EQ(parsed.text("--only"), "hex");
  EXPECT_DOUBLE_EQ(parsed.number("--max-seconds"), 60.0);
  EXPECT_EQ(parsed.text("--output"), "");
  EXPECT_NE(refusal(parser, {"standalone"}).find("unexpected argument 'standalone'"), std::string::npos);
}

TEST(Cli, AbsentOptionWithoutDefaultThrowsOnRead) {
  auto parsed = participantLine().parse({"check", "bar.toml"});
  EXPECT_THROW(parsed.text("--role"), ConfigError);
}

TEST(Cli, DeclarationMistakesAreCaught) {
  Parser parser("p", "p");
  parser.text("--out", "FILE", "");
  EXPECT_THROW(parser.text("--out", "FILE", ""), obm::Error);
  EXPECT_THROW(parser.text("out", "FILE", ""), obm::Error);
  EXPECT_THROW(parser.choice("--mode", {"a", "b"}, "c"), ConfigError);  // default not among the choices
}

}  // namespace
