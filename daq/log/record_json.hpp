#pragma once
// Records as JSON and CSV, for trolley-log (cat --json, export --csv) and for tests and scripts.
// Field names are the payload struct member names of records.hpp (units in the names); times are
// integer ns with the clock in the name (host_time_ns, gps_time_ns; null when unknown).
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daq/log/records.hpp"

namespace trolley::log {

/// The decoded payload of a record as a JSON object. A payload that does not decode gives
/// {"decode_error": "...", "payload_hex": "..."}; unknown types give {"payload_hex": "..."}.
/// RawBytes give {"bytes": n, "text": "<ASCII with \\r \\n \\xNN escapes>"}.
nlohmann::ordered_json payload_to_json(RecordType type, std::span<const std::byte> payload);

/// Header fields plus "payload": payload_to_json(...).
nlohmann::ordered_json record_to_json(const RecordHeader& h, std::span<const std::byte> payload);

/// Flattens a payload object into scalar columns: arrays become name0, name1, ...; nested
/// objects name_field (so an AdcFrame gives scan_duration_ns, raw0.., volts0..). Strings stay
/// strings. Order is the JSON order.
void flatten_json(const nlohmann::ordered_json& j, const std::string& prefix,
                  std::vector<std::pair<std::string, nlohmann::ordered_json>>& out);

/// RFC 4180 quoting of one CSV field when needed.
std::string csv_field(const std::string& s);
/// A scalar JSON value as CSV text (null -> empty, strings quoted when needed, doubles %.17g).
std::string csv_value(const nlohmann::ordered_json& v);

/// Bytes as lower-case hex.
std::string to_hex(std::span<const std::byte> b);
/// Bytes as printable ASCII with C escapes (\r \n \t \\ \xNN).
std::string escape_bytes(std::span<const std::byte> b);

}  // namespace trolley::log
