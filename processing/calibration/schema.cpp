#include "processing/calibration/schema.hpp"

namespace trolley::toml_schema {

using config::Key;

void SchemaReader::walk(config::Table& t, const std::string& prefix) {
  for (auto&& [k, v] : t.raw()) {
    const std::string name(k.str());
    const std::string path = prefix.empty() ? name : prefix + "." + name;
    if (auto it = setters_.find(path); it != setters_.end()) {
      it->second(t, name);
    } else if (v.is_table() && is_table_prefix(path)) {
      t.table(Key::table(name), [&](config::Table& sub) { walk(sub, path); });
    }
    // Anything else is left unread: finish() reports it as an unknown key.
  }
}

bool SchemaReader::is_table_prefix(const std::string& path) const {
  const std::string p = path + ".";
  auto it = setters_.lower_bound(p);
  return it != setters_.end() && it->first.compare(0, p.size(), p) == 0;
}

bool SchemaReader::parse_and_run(std::string_view text, std::string& error) {
  config::Errors errors(source_);
  if (auto doc = config::Document::parse(text, source_, errors)) {
    config::Table root(doc->root(), "", errors);
    walk(root, "");
    root.finish();
  }
  error = errors.text();
  return errors.empty();
}

SchemaReader::Setter number(double& out, double lo, double hi) {
  return [&out, lo, hi](config::Table& t, const std::string& k) { t.get(Key::number(k).range(lo, hi), out); };
}

SchemaReader::Setter integer(int& out, int lo, int hi) {
  return [&out, lo, hi](config::Table& t, const std::string& k) { t.get(Key::integer(k).range(lo, hi), out); };
}

SchemaReader::Setter boolean(bool& out) {
  return [&out](config::Table& t, const std::string& k) { t.get(Key::boolean(k), out); };
}

SchemaReader::Setter string(std::string& out) {
  return [&out](config::Table& t, const std::string& k) { t.get(Key::string(k), out); };
}

SchemaReader::Setter choice(std::string& out, std::vector<std::string> allowed) {
  return [&out, allowed](config::Table& t, const std::string& k) { t.get(Key::choice(k, allowed), out); };
}

SchemaReader::Setter vec3(std::array<double, 3>& out, double limit) {
  return [&out, limit](config::Table& t, const std::string& k) {
    t.get(Key::array(k, config::Type::NumberArray).range(-limit, limit), out);
  };
}

}  // namespace trolley::toml_schema
