#include "config/reader/reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace trolley::config {
namespace {

/// A number as a reader would write it: integers without a decimal point, others shortest.
std::string num_text(double x) {
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char b[40];
  if (x == std::floor(x) && std::fabs(x) < 1e15) std::snprintf(b, sizeof b, "%.0f", x);
  else std::snprintf(b, sizeof b, "%.15g", x);
  return b;
}

Key make(std::string name, Type t, Unit u = unit::none) {
  Key k;
  k.name = std::move(name);
  k.type = t;
  k.unit = u;
  return k;
}

std::string quoted_list(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& c : v) s += (s.empty() ? "\"" : ", \"") + c + "\"";
  return s;
}

}  // namespace

std::string_view type_name(Type t) {
  switch (t) {
    case Type::Boolean: return "boolean";
    case Type::Integer: return "integer";
    case Type::Number: return "number";
    case Type::String: return "string";
    case Type::Choice: return "choice";
    case Type::IntegerArray: return "integer array";
    case Type::NumberArray: return "number array";
    case Type::StringArray: return "string array";
    case Type::Table: return "table";
    case Type::TableArray: return "array of tables";
    case Type::DateTime: return "date-time";
  }
  return "?";
}

Key Key::boolean(std::string name) { return make(std::move(name), Type::Boolean); }
Key Key::integer(std::string name, Unit u) { return make(std::move(name), Type::Integer, u); }
Key Key::number(std::string name, Unit u) { return make(std::move(name), Type::Number, u); }
Key Key::string(std::string name) { return make(std::move(name), Type::String); }
Key Key::choice(std::string name, std::vector<std::string> choices) {
  Key k = make(std::move(name), Type::Choice);
  k.choices = std::move(choices);
  return k;
}
Key Key::array(std::string name, Type item_array_type, Unit u) { return make(std::move(name), item_array_type, u); }
Key Key::table(std::string name) { return make(std::move(name), Type::Table); }
Key Key::tables(std::string name) { return make(std::move(name), Type::TableArray); }
Key Key::datetime(std::string name) { return make(std::move(name), Type::DateTime); }

std::string default_text(const Key& k) {
  struct V {
    std::string operator()(std::monostate) const { return ""; }
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const { return num_text(d); }
    std::string operator()(const std::string& s) const { return "\"" + s + "\""; }
  };
  return std::visit(V{}, k.default_value);
}

std::string range_text(const Key& k) {
  std::string s;
  if (k.type == Type::Choice) return quoted_list(k.choices);
  const bool lo = std::isfinite(k.min), hi = std::isfinite(k.max);
  if (lo && hi) s = num_text(k.min) + ".." + num_text(k.max);
  else if (lo) s = (k.min_exclusive ? "> " : ">= ") + num_text(k.min);
  else if (hi) s = "<= " + num_text(k.max);
  const bool array = k.type == Type::IntegerArray || k.type == Type::NumberArray || k.type == Type::StringArray ||
                     k.type == Type::TableArray;
  if (array && (k.min_items > 0 || k.max_items != std::numeric_limits<size_t>::max())) {
    std::string n = k.min_items == k.max_items ? std::to_string(k.min_items) + " items"
                    : k.max_items == std::numeric_limits<size_t>::max()
                        ? "at least " + std::to_string(k.min_items) + " items"
                        : std::to_string(k.min_items) + ".." + std::to_string(k.max_items) + " items";
    s = s.empty() ? n : n + ", each " + s;
  }
  return s;
}

// ---- Errors --------------------------------------------------------------------------------

void Errors::add(Location at, std::string_view key, std::string_view reason) {
  std::string t = file_ + ":" + std::to_string(at.line) + ":" + std::to_string(at.column) + ": ";
  if (!key.empty()) t += std::string(key) + ": ";
  t += reason;
  items_.push_back({at, std::move(t)});
}

void Errors::add_file(std::string_view reason) { items_.push_back({{}, file_ + ": " + std::string(reason)}); }

std::vector<std::string> Errors::lines() const {
  std::vector<Item> sorted = items_;
  std::stable_sort(sorted.begin(), sorted.end(), [](const Item& a, const Item& b) {
    return a.at.line != b.at.line ? a.at.line < b.at.line : a.at.column < b.at.column;
  });
  std::vector<std::string> out;
  for (auto& i : sorted) out.push_back(std::move(i.text));
  return out;
}

std::string Errors::text() const {
  std::string s;
  for (const auto& l : lines()) s += (s.empty() ? "" : "\n") + l;
  return s;
}

// ---- Document ------------------------------------------------------------------------------

std::optional<Document> Document::parse(std::string_view text, const std::string& file, Errors& errors) {
  Document d;
  try {
    d.root_ = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    errors.add({e.source().begin.line, e.source().begin.column}, "", std::string(e.description()));
    return std::nullopt;
  }
  return d;
}

bool read_file(const std::string& path, std::string& text, Errors& errors) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    errors.add_file(std::string("cannot read: ") + std::strerror(errno));
    return false;
  }
  std::ostringstream s;
  s << in.rdbuf();
  text = s.str();
  return true;
}

bool is_plain_name(std::string_view name) {
  if (name.empty() || name.size() > 64 || name.front() == '.') return false;
  for (char c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

std::optional<Document> Document::load(const std::string& path, std::string& text, Errors& errors) {
  if (!read_file(path, text, errors)) return std::nullopt;
  return parse(text, path, errors);
}

// ---- Table ---------------------------------------------------------------------------------

std::string Table::full(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

Location Table::location() const {
  Location l = loc(t_->source());
  if (l.line == 0) l = {1, 1};  // the root table has no header
  return l;
}

Location Table::location(std::string_view key) const {
  if (const toml::node* n = t_->get(key)) return loc(n->source());
  return location();
}

void Table::error(std::string_view key, std::string_view reason) { errors_->add(location(key), full(key), reason); }

void Table::take(std::string_view key) { read_.emplace_back(key); }

const toml::node* Table::node(const Key& k) {
  take(k.name);
  const toml::node* n = t_->get(k.name);
  if (!n && k.required) errors_->add(location(), full(k.name), "missing (required)");
  return n;
}

bool Table::check_range(const Key& k, const toml::node& n, double x, std::string_view what) {
  const bool low = k.min_exclusive ? !(x > k.min) : !(x >= k.min);
  if (!low && x <= k.max) return true;
  std::string r;
  const bool lo = std::isfinite(k.min), hi = std::isfinite(k.max);
  if (lo && hi) r = "out of range (" + num_text(k.min) + ".." + num_text(k.max) + ")";
  else if (lo) r = std::string("must be ") + (k.min_exclusive ? "> " : ">= ") + num_text(k.min);
  else r = "must be <= " + num_text(k.max);
  errors_->add(loc(n.source()), full(k.name), std::string(what) + r);
  return false;
}

bool Table::get(const Key& k, bool& out) {
  const toml::node* n = node(k);
  if (!n) {
    if (auto* v = std::get_if<bool>(&k.default_value)) out = *v;
    return false;
  }
  if (auto b = n->as_boolean()) {
    out = b->get();
    return true;
  }
  errors_->add(loc(n->source()), full(k.name), "must be true or false");
  return false;
}

bool Table::get_integer(const Key& k, int64_t& out, double type_lo, double type_hi) {
  const toml::node* n = node(k);
  if (!n) {
    if (auto* v = std::get_if<int64_t>(&k.default_value)) out = *v;
    return false;
  }
  auto v = n->as_integer();
  if (!v) {
    errors_->add(loc(n->source()), full(k.name), "must be an integer");
    return false;
  }
  const int64_t x = v->get();
  Key bounded = k;
  bounded.min = std::max(k.min, type_lo);
  bounded.max = std::min(k.max, type_hi);
  if (!check_range(bounded, *n, static_cast<double>(x))) return false;
  out = x;
  return true;
}

bool Table::get(const Key& k, int64_t& out) {
  return get_integer(k, out, -9.2e18, 9.2e18);
}

bool Table::get(const Key& k, double& out) {
  const toml::node* n = node(k);
  if (!n) {
    if (auto* v = std::get_if<double>(&k.default_value)) out = *v;
    else if (auto* i = std::get_if<int64_t>(&k.default_value)) out = static_cast<double>(*i);
    return false;
  }
  double x = 0;
  if (auto i = n->as_integer()) x = static_cast<double>(i->get());
  else if (auto f = n->as_floating_point()) x = f->get();
  else {
    errors_->add(loc(n->source()), full(k.name), "must be a number");
    return false;
  }
  if (!std::isfinite(x)) {
    errors_->add(loc(n->source()), full(k.name), "must be finite");
    return false;
  }
  if (!check_range(k, *n, x)) return false;
  out = x;
  return true;
}

bool Table::get_base(const Key& k, double& out) {
  double x = out / k.unit.to_base;
  const bool ok = get(k, x);
  out = x * k.unit.to_base;
  return ok;
}

bool Table::get(const Key& k, std::chrono::nanoseconds& out) {
  double x = static_cast<double>(out.count()) * 1e-9 / k.unit.to_base;
  const bool ok = get(k, x);
  out = std::chrono::nanoseconds(std::llround(x * k.unit.to_base * 1e9));
  return ok;
}

bool Table::get(const Key& k, std::string& out) {
  const toml::node* n = node(k);
  if (!n) {
    if (auto* v = std::get_if<std::string>(&k.default_value)) out = *v;
    return false;
  }
  auto v = n->value_exact<std::string>();
  if (!v) {
    errors_->add(loc(n->source()), full(k.name), "must be a string");
    return false;
  }
  if (!k.choices.empty() && std::find(k.choices.begin(), k.choices.end(), *v) == k.choices.end()) {
    errors_->add(loc(n->source()), full(k.name),
                 "unknown value \"" + *v + "\" (expected one of: " + quoted_list(k.choices) + ")");
    return false;
  }
  out = *v;
  return true;
}

bool Table::get_choice(const Key& k, size_t& index) {
  std::string s = index < k.choices.size() ? k.choices[index] : std::string();
  const bool ok = get(k, s);
  for (size_t i = 0; i < k.choices.size(); ++i)
    if (k.choices[i] == s) index = i;
  return ok;
}

bool Table::check_items(const Key& k, const toml::node& n, size_t count) {
  if (count >= k.min_items && count <= k.max_items) return true;
  errors_->add(loc(n.source()), full(k.name), "must have " + range_text(Key{k}.range(-INFINITY, INFINITY)));
  return false;
}

template <class T, class Convert>
bool Table::get_array(const Key& k, std::vector<T>& out, std::string_view what, Convert convert) {
  const toml::node* n = node(k);
  if (!n) return false;
  const toml::array* a = n->as_array();
  if (!a) {
    errors_->add(loc(n->source()), full(k.name), "must be an array of " + std::string(what));
    return false;
  }
  if (!check_items(k, *n, a->size())) return false;
  std::vector<T> v;
  bool ok = true;
  for (const toml::node& e : *a) {
    std::string why;
    if (std::optional<T> x = convert(e, why)) {
      v.push_back(std::move(*x));
    } else {
      if (!why.empty()) errors_->add(loc(e.source()), full(k.name), why);
      ok = false;
    }
  }
  if (ok) out = std::move(v);
  return ok;
}

bool Table::get(const Key& k, std::vector<int64_t>& out) {
  return get_array(k, out, "integers", [&](const toml::node& e, std::string& why) -> std::optional<int64_t> {
    auto i = e.as_integer();
    if (!i) return why = "items must be integers", std::nullopt;
    if (!check_range(k, e, static_cast<double>(i->get()), "item ")) return std::nullopt;
    return i->get();
  });
}

bool Table::get(const Key& k, std::vector<double>& out) {
  return get_array(k, out, "numbers", [&](const toml::node& e, std::string& why) -> std::optional<double> {
    auto x = e.value<double>();  // integers too
    if (!x || !std::isfinite(*x)) return why = "items must be finite numbers", std::nullopt;
    if (!check_range(k, e, *x, "item ")) return std::nullopt;
    return *x;
  });
}

bool Table::get(const Key& k, std::array<double, 3>& out) {
  Key three = k;
  three.min_items = three.max_items = 3;
  std::vector<double> v;
  if (!get(three, v)) return false;
  std::copy(v.begin(), v.end(), out.begin());
  return true;
}

bool Table::get(const Key& k, std::vector<std::string>& out) {
  return get_array(k, out, "strings", [&](const toml::node& e, std::string& why) -> std::optional<std::string> {
    auto x = e.value_exact<std::string>();
    if (!x) return why = "items must be strings", std::nullopt;
    if (!k.choices.empty() && std::find(k.choices.begin(), k.choices.end(), *x) == k.choices.end())
      return why = "unknown item \"" + *x + "\" (expected one of: " + quoted_list(k.choices) + ")", std::nullopt;
    return *x;
  });
}

bool Table::get(const Key& k, toml::date_time& out) {
  const toml::node* n = node(k);
  if (!n) return false;
  auto dt = n->value<toml::date_time>();
  if (!dt) {
    errors_->add(loc(n->source()), full(k.name), "must be a TOML date-time like 2026-06-01T08:00:00Z");
    return false;
  }
  out = *dt;
  return true;
}

const toml::table* Table::sub_table(const Key& k) {
  const toml::node* n = node(k);
  if (!n) return nullptr;
  if (const toml::table* t = n->as_table()) return t;
  errors_->add(loc(n->source()), full(k.name), "must be a table");
  return nullptr;
}

const toml::array* Table::sub_array(const Key& k) {
  const toml::node* n = node(k);
  if (!n) return nullptr;
  const toml::array* a = n->as_array();
  if (!a) {
    errors_->add(loc(n->source()), full(k.name), "must be an array of tables");
    return nullptr;
  }
  if (!check_items(k, *n, a->size())) return nullptr;
  return a;
}

void Table::finish() {
  if (finished_) return;
  finished_ = true;
  for (auto&& [key, value] : *t_) {
    if (std::find(read_.begin(), read_.end(), key.str()) == read_.end()) {
      errors_->add(loc(key.source()), full(key.str()), "unknown key");
    }
  }
}

std::string Table::to_json() const {
  std::ostringstream js;
  js << toml::json_formatter{*t_};
  return js.str();
}

}  // namespace trolley::config
