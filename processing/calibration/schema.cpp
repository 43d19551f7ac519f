#include "processing/calibration/schema.hpp"

#include <cmath>
#include <sstream>

namespace trolley::toml_schema {

std::string SchemaReader::where(const toml::node& n, const std::string& path) const {
  return source_ + ":" + std::to_string(n.source().begin.line) + ": " + path + ": ";
}

bool SchemaReader::walk(const toml::table& t, const std::string& prefix, std::string& error) {
  for (const auto& [k, v] : t) {
    const std::string path = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (auto it = setters_.find(path); it != setters_.end()) {
      std::string why;
      if (!it->second(v, why)) {
        error = where(v, path) + why;
        return false;
      }
      continue;
    }
    if (const auto* sub = v.as_table(); sub && is_table_prefix(path)) {
      if (!walk(*sub, path, error)) return false;
      continue;
    }
    error = where(v, path) + "unknown key";
    return false;
  }
  return true;
}

bool SchemaReader::is_table_prefix(const std::string& path) const {
  const std::string p = path + ".";
  auto it = setters_.lower_bound(p);
  return it != setters_.end() && it->first.compare(0, p.size(), p) == 0;
}

bool SchemaReader::parse_and_run(std::string_view text, std::string& error) {
  toml::table doc;
  try {
    doc = toml::parse(text, source_);
  } catch (const toml::parse_error& e) {
    error = source_ + ":" + std::to_string(e.source().begin.line) + ": (syntax): " + std::string(e.description());
    return false;
  }
  return run(doc, error);
}

SchemaReader::Setter number(double& out, double lo, double hi) {
  return [&out, lo, hi](const toml::node& n, std::string& why) {
    std::optional<double> v = n.value<double>();
    if (!n.is_number() || !v) return why = "expected a number", false;
    if (!std::isfinite(*v) || *v < lo || *v > hi) {
      std::ostringstream s;
      s << "value " << *v << " outside [" << lo << ", " << hi << "]";
      return why = s.str(), false;
    }
    out = *v;
    return true;
  };
}

SchemaReader::Setter integer(int& out, int lo, int hi) {
  return [&out, lo, hi](const toml::node& n, std::string& why) {
    if (!n.is_integer()) return why = "expected an integer", false;
    const int64_t v = *n.value<int64_t>();
    if (v < lo || v > hi)
      return why = "value " + std::to_string(v) + " outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]",
             false;
    out = static_cast<int>(v);
    return true;
  };
}

SchemaReader::Setter boolean(bool& out) {
  return [&out](const toml::node& n, std::string& why) {
    if (!n.is_boolean()) return why = "expected true or false", false;
    out = *n.value<bool>();
    return true;
  };
}

SchemaReader::Setter string(std::string& out) {
  return [&out](const toml::node& n, std::string& why) {
    if (!n.is_string()) return why = "expected a string", false;
    out = *n.value<std::string>();
    return true;
  };
}

SchemaReader::Setter choice(std::string& out, std::vector<std::string> allowed) {
  return [&out, allowed](const toml::node& n, std::string& why) {
    if (!n.is_string()) return why = "expected a string", false;
    const auto v = *n.value<std::string>();
    for (const auto& a : allowed)
      if (a == v) return out = v, true;
    why = "'" + v + "' is not one of";
    for (const auto& a : allowed) why += " " + a;
    return false;
  };
}

SchemaReader::Setter vec3(std::array<double, 3>& out, double limit) {
  return [&out, limit](const toml::node& n, std::string& why) {
    const auto* a = n.as_array();
    if (!a || a->size() != 3) return why = "expected an array of three numbers [x, y, z]", false;
    for (size_t i = 0; i < 3; ++i) {
      auto v = (*a)[i].value<double>();
      if (!(*a)[i].is_number() || !v || !std::isfinite(*v) || std::abs(*v) > limit)
        return why = "element " + std::to_string(i) + " must be a number within +-" + std::to_string(limit), false;
      out[i] = *v;
    }
    return true;
  };
}

}  // namespace trolley::toml_schema
