#pragma once
// Dotted-path key tables ("gauge.base_m") over the project's one TOML reader (config/reader/):
// each known key path has a setter that reads it with a config::Key (type, range); everything
// else is `unknown key`; every error is `source:line:col: key: reason`, all of them at once.
// Used by the processing configuration (processing/pipeline/config.cpp).
#include <array>
#include <functional>
#include <map>
#include <string>

#include "config/reader/reader.hpp"

namespace trolley::toml_schema {

class SchemaReader {
 public:
  explicit SchemaReader(std::string source) : source_(std::move(source)) {}

  /// Reads one key (its last path component `key`) from the table that holds it.
  using Setter = std::function<void(config::Table& table, const std::string& key)>;
  void key(const std::string& path, Setter s) { setters_[path] = std::move(s); }

  /// Parses `text` and applies it; false with `error` (every error, one per line) on any error.
  bool parse_and_run(std::string_view text, std::string& error);

 private:
  void walk(config::Table& t, const std::string& prefix);
  bool is_table_prefix(const std::string& path) const;

  std::string source_;
  std::map<std::string, Setter> setters_;
};

/// Setters for the common value kinds; the referenced variable must outlive parse_and_run().
SchemaReader::Setter number(double& out, double lo, double hi);
SchemaReader::Setter integer(int& out, int lo, int hi);
SchemaReader::Setter boolean(bool& out);
SchemaReader::Setter string(std::string& out);
/// A string that must be one of `allowed`.
SchemaReader::Setter choice(std::string& out, std::vector<std::string> allowed);
/// An array of three numbers, each within +-limit.
SchemaReader::Setter vec3(std::array<double, 3>& out, double limit);

}  // namespace trolley::toml_schema
