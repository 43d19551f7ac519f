#pragma once
// The one strict TOML reader of the project (daemon configuration, sensor kinds, scenarios,
// calibration). Built on toml++; depends on nothing else of the project, so every layer can use
// it. What it guarantees:
//   - every error reads `file:line:col: key: reason`, key being the full dotted path
//     (`sensor[1].channels[0].name`); a key that is missing points at its table;
//   - errors are collected, not thrown: one pass reports all of them (config::Errors);
//   - keys nobody read are errors (`unknown key`), reported by Table::finish();
//   - a key is declared once (config::Key: type, unit, default, range, documentation), and the
//     same declaration checks the value and documents it (trolleyd --list-kinds).
#include <array>
#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <toml++/toml.h>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

namespace trolley::config {

/// The unit a key's value is written in, and its factor to the SI (or base) unit.
struct Unit {
  std::string_view symbol;   ///< as in key names and documentation: "ms", "Hz", "m", "MiB"
  double to_base = 1.0;      ///< value as written × to_base = value in s, Hz, m, rad, V, bytes
};
namespace unit {
inline constexpr Unit none{"", 1.0};
inline constexpr Unit s{"s", 1.0};
inline constexpr Unit ms{"ms", 1e-3};
inline constexpr Unit hz{"Hz", 1.0};
inline constexpr Unit m{"m", 1.0};
inline constexpr Unit mm{"mm", 1e-3};
inline constexpr Unit rad{"rad", 1.0};
inline constexpr Unit volt{"V", 1.0};
inline constexpr Unit counts{"counts", 1.0};
inline constexpr Unit kib{"KiB", 1024.0};
inline constexpr Unit mib{"MiB", 1024.0 * 1024.0};
}  // namespace unit

enum class Type { Boolean, Integer, Number, String, Choice, IntegerArray, NumberArray, StringArray, Table, TableArray, DateTime };
/// "boolean", "integer", "number", "string", "choice", "integer array", ...
std::string_view type_name(Type t);

/// A key's default: none, or a value of the key's type.
using Value = std::variant<std::monostate, bool, int64_t, double, std::string>;

/// The declaration of one key. Built with the named constructors and chained setters:
///   Key::number("rate_hz", unit::hz).range(5, 1000).def(20.0).doc("scans per second")
struct Key {
  std::string name;
  Type type = Type::Number;
  Unit unit = unit::none;
  Value default_value;          ///< applied when the key is absent; monostate: the caller's value stays
  bool required = false;
  double min = -std::numeric_limits<double>::infinity();   ///< numbers, integers and array items, in `unit`
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;   ///< value must be > min (not >=)
  std::vector<std::string> choices;   ///< Choice: the allowed strings
  size_t min_items = 0, max_items = std::numeric_limits<size_t>::max();   ///< arrays
  std::string help;             ///< one line, the text the example configuration shows
  std::string when;             ///< when the key applies, e.g. `transport = "tcp"`; empty = always
  std::vector<Key> fields;      ///< Table/TableArray: the keys of each table (documentation)

  static Key boolean(std::string name);
  static Key integer(std::string name, Unit u = unit::none);
  static Key number(std::string name, Unit u = unit::none);
  static Key string(std::string name);
  static Key choice(std::string name, std::vector<std::string> choices);
  static Key array(std::string name, Type item_array_type, Unit u = unit::none);
  static Key table(std::string name);
  static Key tables(std::string name);
  static Key datetime(std::string name);

  Key& range(double lo, double hi) { min = lo; max = hi; return *this; }
  Key& at_least(double lo) { min = lo; return *this; }
  Key& above(double lo) { min = lo; min_exclusive = true; return *this; }
  Key& items(size_t lo, size_t hi) { min_items = lo; max_items = hi; return *this; }
  Key& def(Value v) { default_value = std::move(v); return *this; }
  Key& need() { required = true; return *this; }
  Key& doc(std::string text) { help = std::move(text); return *this; }
  Key& only_when(std::string condition) { when = std::move(condition); return *this; }
  Key& with_fields(std::vector<Key> keys) { fields = std::move(keys); return *this; }
};

/// The default as TOML would write it ("20", "\"tcp\"", "true"); "" when there is none.
std::string default_text(const Key& k);
/// The accepted values in words ("5..1000", "> 0", "\"tcp\", \"rtu\"", "2 items"); "" = any.
std::string range_text(const Key& k);

/// Where something is in a file (1-based; 0 = unknown).
struct Location {
  uint32_t line = 0;
  uint32_t column = 0;
};

/// The errors of one file, each `file:line:col: key: reason`.
class Errors {
 public:
  explicit Errors(std::string file) : file_(std::move(file)) {}
  void add(Location at, std::string_view key, std::string_view reason);
  /// An error about the file itself: `file: reason` (cannot read, ...).
  void add_file(std::string_view reason);
  bool empty() const { return items_.empty(); }
  size_t size() const { return items_.size(); }
  /// Every error, ordered by position in the file (reading order for equal positions).
  std::vector<std::string> lines() const;
  /// lines() joined with '\n'.
  std::string text() const;
  const std::string& file() const { return file_; }

 private:
  struct Item {
    Location at;
    std::string text;
  };
  std::string file_;
  std::vector<Item> items_;
};

class Table;

/// Reads a whole file into `text`; false with the error `file: cannot read: reason`.
bool read_file(const std::string& path, std::string& text, Errors& errors);

/// A name that is safe as a file name and in a list: [A-Za-z0-9._-], 1..64 characters, not
/// starting with '.' (so never "." or "..", never hidden).
bool is_plain_name(std::string_view name);

/// A parsed file. A syntax error is one error (toml++ stops at the first).
class Document {
 public:
  static std::optional<Document> parse(std::string_view text, const std::string& file, Errors& errors);
  /// Reads a file; an unreadable file is the error `file: cannot read: reason`.
  static std::optional<Document> load(const std::string& path, std::string& text, Errors& errors);
  const toml::table& root() const { return root_; }

 private:
  toml::table root_;
};

/// One table being read. Every get() marks its key as read; finish() reports the others.
/// A get() returns true when the key was present and valid (its value is in `out`); when it is
/// absent, `out` takes the key's default if it has one and is left alone otherwise.
class Table {
 public:
  Table(const toml::table& t, std::string path, Errors& errors) : t_(&t), path_(std::move(path)), errors_(&errors) {}

  const std::string& path() const { return path_; }
  std::string full(std::string_view key) const;
  Location location() const;
  Location location(std::string_view key) const;   ///< of the key's value, else of the table
  bool has(std::string_view key) const { return t_->contains(key); }
  /// An error about `key` (at its value, or at the table when it is absent).
  void error(std::string_view key, std::string_view reason);
  /// Marks `key` as read without reading it.
  void take(std::string_view key);
  Errors& errors() { return *errors_; }

  bool get(const Key& k, bool& out);
  bool get(const Key& k, int64_t& out);
  template <class I>
    requires(std::is_integral_v<I> && !std::is_same_v<I, bool> && !std::is_same_v<I, int64_t>)
  bool get(const Key& k, I& out) {
    int64_t v = static_cast<int64_t>(out);
    const bool ok = get_integer(k, v, static_cast<double>(std::numeric_limits<I>::min()),
                                static_cast<double>(std::numeric_limits<I>::max()));
    out = static_cast<I>(v);  // unchanged, the default, or the valid value
    return ok;
  }
  /// A number (integer or float) as written, in the key's unit.
  bool get(const Key& k, double& out);
  /// A number converted to the base unit (value × unit.to_base).
  bool get_base(const Key& k, double& out);
  /// A duration (the key's unit is a time unit); rounded to ns.
  bool get(const Key& k, std::chrono::nanoseconds& out);
  /// A string; for a Choice key one of its choices.
  bool get(const Key& k, std::string& out);
  /// A Choice key as the index of its value in k.choices.
  bool get_choice(const Key& k, size_t& index);
  /// A Choice key mapped onto `values` (same order as k.choices).
  template <class E, size_t N>
  bool get(const Key& k, E& out, const std::array<E, N>& values) {
    size_t i = 0;
    for (; i < N; ++i)
      if (values[i] == out) break;
    if (!get_choice(k, i)) {
      if (i < N) out = values[i];
      return false;
    }
    out = values[i];
    return true;
  }
  bool get(const Key& k, std::vector<int64_t>& out);
  bool get(const Key& k, std::vector<double>& out);
  bool get(const Key& k, std::array<double, 3>& out);
  bool get(const Key& k, std::vector<std::string>& out);
  bool get(const Key& k, toml::date_time& out);

  /// A nested table: runs f(Table&) and then finish() on it. False when absent or not a table.
  template <class F>
  bool table(const Key& k, F&& f) {
    const toml::table* t = sub_table(k);
    if (!t) return false;
    Table r(*t, full(k.name), *errors_);
    f(r);
    r.finish();
    return true;
  }
  /// An array of tables ([[key]] or key = [{...}, ...]): f(Table&, index) for each, then
  /// finish() on each. Returns the number of tables read.
  template <class F>
  size_t tables(const Key& k, F&& f) {
    const toml::array* a = sub_array(k);
    if (!a) return 0;
    size_t n = 0;
    for (size_t i = 0; i < a->size(); ++i) {
      const std::string p = full(k.name) + "[" + std::to_string(i) + "]";
      const toml::table* t = (*a)[i].as_table();
      if (!t) {
        errors_->add(loc((*a)[i].source()), p, "must be a table");
        continue;
      }
      Table r(*t, p, *errors_);
      f(r, i);
      r.finish();
      ++n;
    }
    return n;
  }
  /// Reports every key no get()/take() read as `unknown key`. Idempotent.
  void finish();
  /// The table as JSON text (toml++'s json_formatter), e.g. for a manifest.
  std::string to_json() const;
  const toml::table& raw() const { return *t_; }

 private:
  static Location loc(const toml::source_region& r) { return {r.begin.line, r.begin.column}; }
  const toml::node* node(const Key& k);
  bool get_integer(const Key& k, int64_t& out, double type_lo, double type_hi);
  bool check_range(const Key& k, const toml::node& n, double x, std::string_view what = "");
  const toml::table* sub_table(const Key& k);
  const toml::array* sub_array(const Key& k);
  bool check_items(const Key& k, const toml::node& n, size_t count);
  /// An array whose items `convert(node, why)` turns into T (nullopt with `why`, or with an
  /// error already reported and `why` empty).
  template <class T, class Convert>
  bool get_array(const Key& k, std::vector<T>& out, std::string_view what, Convert convert);
  const toml::table* t_;
  std::string path_;
  Errors* errors_;
  std::vector<std::string> read_;
  bool finished_ = false;
};

}  // namespace trolley::config
