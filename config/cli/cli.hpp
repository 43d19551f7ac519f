#pragma once
// Command-line parsing for the trolley programs, on CLI11 (Debian libcli11-dev).
//
// Conventions every program follows:
//   - `--help` / `-h` on the program and on every subcommand prints its help on stdout, exit 0;
//   - a usage error (unknown option or subcommand, missing or malformed value, missing
//     positional) prints "PROGRAM [SUBCOMMAND]: REASON" and a pointer to --help on stderr,
//     exit 2 (kUsageError);
//   - `--version` where a program has one prints "PROGRAM VERSION" on stdout, exit 0.
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

namespace trolley::cli {

/// Exit status of a usage error, the same in every program.
inline constexpr int kUsageError = 2;

/// Gives `app` the project's help layout ("usage:" lower case, wide option column). Call before
/// adding subcommands: they share the layout.
void setup(CLI::App& app);

/// Rejects a leading '-' on an unsigned option's value: CLI11 (like strtoull) would otherwise
/// turn "-1" into 2^64 - 1. Use as ->check(cli::Unsigned()).
CLI::Validator Unsigned();

/// Adds `--version` printing "NAME VERSION".
void add_version(CLI::App& app, const std::string& version);

/// Parses argv. nullopt: parsed, the program goes on. Otherwise the exit status to return now:
/// 0 after --help / --version (printed on stdout), kUsageError after a usage error (reason on
/// stderr, see above).
[[nodiscard]] std::optional<int> parse(CLI::App& app, int argc, const char* const* argv);

/// A usage error found after parsing (a value CLI11 cannot check): prints "COMMAND: REASON" and
/// the pointer to "COMMAND --help" on stderr; returns kUsageError.
int usage_error(const std::string& command, const std::string& reason);

/// The name of the deepest subcommand given, with its parents ("trolley-log cat").
std::string command_path(const CLI::App& app);

}  // namespace trolley::cli
