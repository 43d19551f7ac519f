#include "drivers/nmea/epoch.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

#include "timing/utc.hpp"

namespace trolley::nmea {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// TimeOfDay back to "hhmmss.fffffffff" for timing/utc.hpp (exact, ns resolution).
struct HhmmssText {
  char buf[64];
  explicit HhmmssText(const TimeOfDay& t) {
    std::snprintf(buf, sizeof buf, "%02u%02u%02lld.%09lld", static_cast<unsigned>(t.hour),
                  static_cast<unsigned>(t.minute), static_cast<long long>(t.second_ns / 1000000000),
                  static_cast<long long>(t.second_ns % 1000000000));
  }
  std::string_view view() const { return buf; }
};

log::GpsFix empty_fix() {
  log::GpsFix f;
  f.lat_deg = f.lon_deg = f.alt_msl_m = f.geoid_sep_m = f.hdop = kNaN;
  f.sigma_lat_m = f.sigma_lon_m = f.sigma_alt_m = f.grid_north_m = f.grid_east_m = kNaN;
  f.quality = 0;
  f.satellites = 0;
  return f;
}

void set(double& dst, const std::optional<double>& v) {
  if (v) dst = *v;
}

bool claims_fix(const Message& m) {
  return std::visit(
      [](const auto& x) {
        if constexpr (requires { x.fix_valid(); }) return x.fix_valid();
        else return false;
      },
      m);
}

}  // namespace

uint8_t gga_quality_from_trimble(uint8_t q) {
  switch (q) {
    case 1: return 1;
    case 3: case 7: case 9: case 12: return 4;
    case 2: case 6: case 8: case 10: case 14: case 15: return 5;
    case 4: case 5: case 11: case 13: return 2;
    default: return 0;
  }
}

uint8_t gga_quality_from_mode(char mode) {
  switch (mode) {
    case 'R': return 4;
    case 'F': return 5;
    case 'D': case 'P': return 2;
    case 'A': case 'E': case 'M': case 'S': return 1;
    default: return 0;
  }
}

std::optional<GpsTime> EpochAssembler::gps_time(const Message& m) {
  const std::optional<TimeOfDay> t = message_time(m);
  if (!t) return std::nullopt;
  const HhmmssText hhmmss(*t);
  if (const std::optional<Date> d = message_date(m)) {
    const auto g = timing::gps_from_nmea(hhmmss.view(), d->day, d->month, d->year, nullptr, config_.reference);
    if (g) last_dated_ = *g;
    return g;
  }
  const GpsTime ref = last_dated_ ? *last_dated_ : config_.reference ? *config_.reference : timing::gps_from_unix(unix_now());
  const auto g = timing::gps_from_time_of_day(hhmmss.view(), ref);
  if (g && last_dated_) last_dated_ = *g;  // keep tracking across days without a dated sentence
  return g;
}

std::optional<log::TimeMessage> EpochAssembler::time_message(const Message& m) {
  log::TimeMessage tm;
  tm.gps_source = config_.gps_source;
  if (std::holds_alternative<Zda>(m)) {
    tm.kind = log::TimeMessageKind::Zda;
    if (!std::get<Zda>(m).date) return std::nullopt;
  } else if (auto* g = std::get_if<Gga>(&m)) {
    tm.kind = log::TimeMessageKind::Gga;
    if (!g->fix_valid()) return std::nullopt;
  } else if (auto* r = std::get_if<Rmc>(&m)) {
    tm.kind = log::TimeMessageKind::Rmc;
    if (!r->fix_valid() || !r->date) return std::nullopt;
  } else if (auto* n = std::get_if<Gns>(&m)) {
    tm.kind = log::TimeMessageKind::Gns;
    if (!n->fix_valid()) return std::nullopt;
  } else if (auto* p = std::get_if<Pjk>(&m)) {
    tm.kind = log::TimeMessageKind::Pjk;
    if (!p->fix_valid() || !p->date) return std::nullopt;
  } else if (auto* k = std::get_if<Ggk>(&m)) {
    tm.kind = log::TimeMessageKind::Ggk;
    if (!k->fix_valid() || !k->date) return std::nullopt;
  } else {
    return std::nullopt;
  }
  const auto g = gps_time(m);
  if (!g) return std::nullopt;
  tm.reported = *g;
  return tm;
}

void EpochAssembler::start(int64_t key, HostTime arrival) {
  pending_ = true;
  pending_valid_ = false;
  pending_key_ = key;
  pending_host_ = arrival;
  pending_epoch_.reset();
  cur_ = empty_fix();
}

void EpochAssembler::merge(const Message& m) {
  if (auto* g = std::get_if<Gga>(&m)) {
    set(cur_.lat_deg, g->lat_deg);
    set(cur_.lon_deg, g->lon_deg);
    set(cur_.alt_msl_m, g->alt_msl_m);
    set(cur_.geoid_sep_m, g->geoid_sep_m);
    set(cur_.hdop, g->hdop);
    if (g->quality) cur_.quality = *g->quality;
    if (g->satellites) cur_.satellites = *g->satellites;
  } else if (auto* n = std::get_if<Gns>(&m)) {
    set(cur_.lat_deg, n->lat_deg);
    set(cur_.lon_deg, n->lon_deg);
    set(cur_.alt_msl_m, n->alt_msl_m);
    set(cur_.geoid_sep_m, n->geoid_sep_m);
    set(cur_.hdop, n->hdop);
    if (n->satellites) cur_.satellites = *n->satellites;
    if (cur_.quality == 0) {
      uint8_t q = 0;
      for (char c : n->mode_text()) q = std::max(q, gga_quality_from_mode(c));
      cur_.quality = q;
    }
  } else if (auto* r = std::get_if<Rmc>(&m)) {
    set(cur_.lat_deg, r->lat_deg);
    set(cur_.lon_deg, r->lon_deg);
    if (cur_.quality == 0 && r->fix_valid()) cur_.quality = gga_quality_from_mode(r->mode.value_or('A'));
  } else if (auto* s = std::get_if<Gst>(&m)) {
    set(cur_.sigma_lat_m, s->sigma_lat_m);
    set(cur_.sigma_lon_m, s->sigma_lon_m);
    set(cur_.sigma_alt_m, s->sigma_alt_m);
  } else if (auto* p = std::get_if<Pjk>(&m)) {
    set(cur_.grid_north_m, p->grid_north_m);
    set(cur_.grid_east_m, p->grid_east_m);
    if (p->satellites) cur_.satellites = *p->satellites;
    if (cur_.quality == 0 && p->quality) cur_.quality = gga_quality_from_trimble(*p->quality);
  } else if (auto* k = std::get_if<Ggk>(&m)) {
    set(cur_.lat_deg, k->lat_deg);
    set(cur_.lon_deg, k->lon_deg);
    if (k->satellites) cur_.satellites = *k->satellites;
    if (cur_.quality == 0 && k->quality) cur_.quality = gga_quality_from_trimble(*k->quality);
  }
}

bool EpochAssembler::add(const Message& m, HostTime arrival) {
  const std::optional<TimeOfDay> t = message_time(m);
  if (!t) return false;
  bool completed = false;
  if (pending_ && pending_key_ != t->ns_of_day()) completed = flush();
  if (!pending_) start(t->ns_of_day(), arrival);
  const std::optional<GpsTime> g = gps_time(m);
  if (g && (!pending_epoch_ || message_date(m))) pending_epoch_ = g;
  if (claims_fix(m)) pending_valid_ = true;
  merge(m);
  return completed;
}

bool EpochAssembler::flush() {
  if (!pending_) return false;
  pending_ = false;
  if (!pending_valid_ || !pending_epoch_) return false;
  done_ = cur_;
  done_.epoch = *pending_epoch_;
  done_host_ = pending_host_;
  return true;
}

}  // namespace trolley::nmea
