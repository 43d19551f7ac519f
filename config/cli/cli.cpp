#include "config/cli/cli.hpp"

#include <cstdio>

namespace trolley::cli {

void setup(CLI::App& app) {
  auto fmt = std::make_shared<CLI::Formatter>();
  fmt->label("Usage", "usage");
  fmt->column_width(28);
  app.formatter(fmt);
  app.set_help_flag("-h,--help", "print this help and exit");
}

CLI::Validator Unsigned() {
  return CLI::Validator(
      [](std::string& v) { return !v.empty() && v[0] == '-' ? "not a non-negative integer: " + v : std::string(); },
      "", "unsigned");
}

void add_version(CLI::App& app, const std::string& version) {
  app.set_version_flag("--version", app.get_name() + " " + version, "print the version and exit");
}

std::string command_path(const CLI::App& app) {
  std::string path = app.get_name();
  const CLI::App* a = &app;
  for (;;) {
    const auto subs = a->get_subcommands();
    if (subs.empty()) break;
    a = subs.front();
    path += " " + a->get_name();
  }
  return path;
}

int usage_error(const std::string& command, const std::string& reason) {
  std::fprintf(stderr, "%s: %s\nrun '%s --help' for usage\n", command.c_str(), reason.c_str(), command.c_str());
  return kUsageError;
}

std::optional<int> parse(CLI::App& app, int argc, const char* const* argv) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --help-all, --version
    // CLI11 checks for a missing subcommand before unexpected arguments: name the word given.
    const auto left = app.remaining();
    const CLI::App& declared = app;
    const bool has_subcommands = !declared.get_subcommands(std::function<bool(const CLI::App*)>()).empty();
    if (has_subcommands && app.get_subcommands().empty() && !left.empty())
      return usage_error(app.get_name(), "unknown command '" + left.front() + "'");
    return usage_error(command_path(app), e.what());
  }
}

}  // namespace trolley::cli
