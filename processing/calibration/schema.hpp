#pragma once
// A strict reader for TOML configuration files with a fixed schema: every known key path has a
// setter that checks type and range; anything else is an error reported as
// `source:line: key: reason`. Used by calibration.toml and the processing configuration.
#include <array>
#include <functional>
#include <map>
#include <string>
#include <toml++/toml.h>

namespace trolley::toml_schema {

class SchemaReader {
 public:
  explicit SchemaReader(std::string source) : source_(std::move(source)) {}

  /// Setter for one key path ("gauge.base_m"); returns false with `why` on a bad value.
  using Setter = std::function<bool(const toml::node&, std::string& why)>;
  void key(const std::string& path, Setter s) { setters_[path] = std::move(s); }

  /// Applies the document; false with `error` at the first unknown key or bad value.
  bool run(const toml::table& root, std::string& error) { return walk(root, "", error); }

  /// Parses `text` and applies it; syntax errors are reported as `source:line: (syntax): ...`.
  bool parse_and_run(std::string_view text, std::string& error);

 private:
  std::string where(const toml::node& n, const std::string& path) const;
  bool walk(const toml::table& t, const std::string& prefix, std::string& error);
  bool is_table_prefix(const std::string& path) const;

  std::string source_;
  std::map<std::string, Setter> setters_;
};

/// Setters for the common value kinds; the referenced variable must outlive run().
SchemaReader::Setter number(double& out, double lo, double hi);
SchemaReader::Setter integer(int& out, int lo, int hi);
SchemaReader::Setter boolean(bool& out);
SchemaReader::Setter string(std::string& out);
/// A string that must be one of `allowed`.
SchemaReader::Setter choice(std::string& out, std::vector<std::string> allowed);
/// An array of three numbers, each within +-limit.
SchemaReader::Setter vec3(std::array<double, 3>& out, double limit);

}  // namespace trolley::toml_schema
