// What every [[sensor]] table shares, look-up by name, health, and `trolleyd --list-kinds`.
#include <cstdio>

#include "drivers/kinds/kinds.hpp"

namespace trolley::drivers {
namespace {

using config::Key;

/// One key on one line: name, type and unit, range, default or "required", condition, text.
void describe_key(std::string& out, const Key& k, int indent) {
  std::string spec(config::type_name(k.type));
  if (!k.unit.symbol.empty()) spec += " [" + std::string(k.unit.symbol) + "]";
  if (const std::string r = config::range_text(k); !r.empty()) spec += ", " + r;
  if (k.required) spec += ", required";
  else if (const std::string d = config::default_text(k); !d.empty()) spec += ", default " + d;
  if (!k.when.empty()) spec += ", when " + k.when;
  char line[512];
  std::snprintf(line, sizeof line, "%*s%-20s %s\n", indent, "", k.name.c_str(), spec.c_str());
  out += line;
  if (!k.help.empty()) out += std::string(static_cast<size_t>(indent) + 21, ' ') + k.help + "\n";
  for (const Key& f : k.fields) describe_key(out, f, indent + 2);
}

}  // namespace

const SensorKind* find_kind(std::string_view name) {
  for (const SensorKind* k : sensor_kinds())
    if (k->name == name) return k;
  return nullptr;
}

std::string kind_names() {
  std::string s;
  for (const SensorKind* k : sensor_kinds()) s += (s.empty() ? "" : ", ") + std::string(k->name);
  return s;
}

const CommonSensorKeys& common_sensor_keys() {
  static const CommonSensorKeys k{
      Key::string("name").need().doc("unique, [A-Za-z0-9._-], at most 64 characters; shown in status and the manifest"),
      Key::string("kind").need().doc("one of the kinds below"),
      Key::boolean("enabled").def(true).doc("false = parsed but not started"),
      Key::integer("rt_priority").range(0, 99).def(int64_t{0}).doc("SCHED_FIFO priority of its thread; 0 = normal scheduling"),
      Key::integer("cpu").range(-1, 1023).def(int64_t{-1}).doc("CPU its thread is pinned to; -1 = any"),
  };
  return k;
}

std::string_view counter_name(Counter c) {
  switch (c) {
    case Counter::Records: return "records";
    case Counter::Bytes: return "bytes";
    case Counter::Errors: return "errors";
    case Counter::DecodeErrors: return "decode_errors";
    case Counter::Reconnects: return "reconnects";
  }
  return "?";
}

std::string health(const SensorKind& kind, std::string_view state, double last_record_age_s) {
  if (state != "connected") return std::string(state);
  if (!(last_record_age_s <= kind.stale_after_s)) return "stale";  // NaN (no record yet) too
  return "ok";
}

std::string describe_kinds() {
  std::string out = "Keys of every [[sensor]] table:\n";
  for (const Key& k : common_sensor_keys().all()) describe_key(out, k, 2);
  for (const SensorKind* k : sensor_kinds()) {
    out += "\n" + std::string(k->name) + " (drivers/" + std::string(k->family) + "): " + std::string(k->summary) + "\n";
    std::string list;
    for (log::RecordType r : k->records) list += (list.empty() ? "" : ", ") + std::string(log::type_name(r));
    out += "  records:  " + list + "\n";
    list.clear();
    for (Counter c : k->counters) list += (list.empty() ? "" : ", ") + std::string(counter_name(c));
    out += "  counters: " + list + "\n";
    char h[96];
    std::snprintf(h, sizeof h, "  health:   stale after %g s without a record\n", k->stale_after_s);
    out += h;
    out += "  keys:\n";
    for (const Key& key : k->keys) describe_key(out, key, 4);
    out += "  example:\n";
    std::string_view ex = k->example;
    while (!ex.empty()) {
      const size_t nl = ex.find('\n');
      out += "    " + std::string(ex.substr(0, nl)) + "\n";
      ex = nl == std::string_view::npos ? std::string_view() : ex.substr(nl + 1);
    }
  }
  return out;
}

}  // namespace trolley::drivers
