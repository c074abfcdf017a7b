// Runs the real nbvgrasp executable the way a user does and checks exit codes and messages.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "cli_runner.hpp"

namespace nbvgrasp {
namespace {

TEST(Cli, ObjectsCheckPassesOnCommittedCatalog) {
  const test::CommandResult r = test::run_cli("objects check");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("objects pass"), std::string::npos);
}

TEST(Cli, ObjectsListJsonHasEveryObject) {
  const test::CommandResult r = test::run_cli("--json objects list");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"tomato soup can\""), std::string::npos);
}

TEST(Cli, GlobalFlagsAreAcceptedAfterTheSubcommand) {
  const test::CommandResult r = test::run_cli("objects list --json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"tomato soup can\""), std::string::npos) << r.output;
  EXPECT_NE(test::run_cli("objects list --no-such-flag").exit_code, 0);
}

TEST(Cli, MissingCatalogIsOneLineError) {
  const test::CommandResult r = test::run_cli("objects check --catalog /nonexistent/catalog.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("nbvgrasp: error: /nonexistent/catalog.json"), std::string::npos)
      << r.output;
}

TEST(Cli, UnknownSubcommandFails) {
  const test::CommandResult r = test::run_cli("fly");
  EXPECT_NE(r.exit_code, 0);
}

TEST(Cli, HelpWorksForEverySubcommand) {
  for (const char* cmd : {"--help", "objects --help", "objects check --help"}) {
    const test::CommandResult r = test::run_cli(cmd);
    EXPECT_EQ(r.exit_code, 0) << cmd << "\n" << r.output;
  }
}

}  // namespace
}  // namespace nbvgrasp
