#include "processing/pipeline/load.hpp"

#include <cmath>
#include <cstdio>

#include "drivers/nmea/framer.hpp"
#include "drivers/nmea/sentences.hpp"
#include "timing/utc.hpp"

namespace trolley::pipeline {
namespace {

std::optional<GpsTime> to_gps(const nmea::TimeOfDay& t, const nmea::Date& d) {
  timing::UtcDateTime u;
  u.year = d.year;
  u.month = d.month;
  u.day = d.day;
  u.hour = t.hour;
  u.minute = t.minute;
  u.second_ns = t.second_ns;
  return timing::gps_from_utc(u);
}

// Turns a raw NMEA byte stream of one source into epochs and time messages. Sentences that
// carry only a time of day take their date from the last full date seen (RMC, ZDA, PJK, GGK),
// or from the run's start time before any.
class NmeaAssembler {
 public:
  NmeaAssembler(RawRun& run, double char_time_ns) : run_(run), char_ns_(char_time_ns) {
    if (run.manifest_ok && run.manifest.start_unix.ns() != 0)
      reference_ = timing::gps_from_unix(run.manifest.start_unix);
  }

  void feed(HostTime chunk_first_byte, std::span<const std::byte> bytes) {
    const uint64_t chunk_offset = framer_.offset();
    for (size_t i = 0; i < bytes.size(); ++i) {
      if (framer_.push(bytes[i])) {
        const auto& f = framer_.frame();
        const double rel = static_cast<double>(static_cast<int64_t>(f.offset) - static_cast<int64_t>(chunk_offset));
        // A sentence that began in an earlier chunk keeps that chunk's back-dated start.
        const HostTime start = f.offset >= chunk_offset
                                   ? chunk_first_byte + Duration::from_ns(std::llround(rel * char_ns_))
                                   : pending_start_;
        on_frame(f, start);
      }
    }
    if (framer_.in_sentence() && pending_start_.ns() == 0) pending_start_ = chunk_first_byte;
    if (!framer_.in_sentence()) pending_start_ = HostTime{};
  }

  void finish() {
    if (framer_.finish()) on_frame(framer_.frame(), pending_start_);
    flush();
  }

 private:
  void on_frame(const nmea::Frame& f, HostTime start) {
    auto& c = run_.nmea;
    ++c.sentences;
    if (f.status == nmea::FrameStatus::BadChecksum || f.status == nmea::FrameStatus::BadChecksumField) ++c.checksum_errors;
    else if (!f.trusted()) ++c.other_frame_errors;
    if (!f.trusted()) return;  // untrusted sentences never reach the solution
    ++c.trusted;
    const auto d = nmea::decode(f.text);
    if (!d.ok()) {
      ++c.decode_errors;
      return;
    }
    if (!d.supported()) {
      ++c.unsupported;
      return;
    }
    if (auto date = nmea::message_date(d.message)) last_date_ = *date;
    const auto tod = nmea::message_time(d.message);
    if (!tod) return;
    std::optional<GpsTime> t;
    if (auto date = nmea::message_date(d.message)) t = to_gps(*tod, *date);
    else if (last_date_) {
      t = to_gps(*tod, *last_date_);
      // Midnight: a time of day far behind the last epoch belongs to the next day.
      if (t && cur_ && (*t - cur_->epoch) < Duration::from_s(-43200)) t = *t + Duration::from_s(86400);
    } else if (reference_) {
      // Only the hhmmss field is needed; rebuild it from the decoded time of day.
      char buf[32];
      std::snprintf(buf, sizeof buf, "%02u%02u%02lld.%09lld", unsigned(tod->hour), unsigned(tod->minute),
                    static_cast<long long>(tod->second_ns / 1000000000), static_cast<long long>(tod->second_ns % 1000000000));
      t = timing::gps_from_time_of_day(buf, *reference_);
      if (t) ++run_.nmea.epochs_without_date;
    }
    if (!t) {
      ++c.decode_errors;
      return;
    }
    if (!cur_ || cur_->epoch != *t) {
      flush();
      cur_ = GnssEpoch{};
      cur_->epoch = *t;
      cur_->arrival = start;
    }
    GnssEpoch& e = *cur_;
    log::TimeMessageKind kind = log::TimeMessageKind::Other;
    if (const auto* g = std::get_if<nmea::Gga>(&d.message)) {
      kind = log::TimeMessageKind::Gga;
      if (g->fix_valid()) {
        e.lat_deg = *g->lat_deg;
        e.lon_deg = *g->lon_deg;
      }
      e.quality = g->quality.value_or(0);
      e.satellites = g->satellites.value_or(0);
      e.hdop = g->hdop.value_or(NAN);
      e.alt_msl_m = g->alt_msl_m.value_or(NAN);
      e.geoid_sep_m = g->geoid_sep_m.value_or(NAN);
      if (g->alt_msl_m) e.h_ellipsoid_m = *g->alt_msl_m + g->geoid_sep_m.value_or(0.0);
    } else if (const auto* s = std::get_if<nmea::Gst>(&d.message)) {
      e.sigma_lat_m = s->sigma_lat_m.value_or(NAN);
      e.sigma_lon_m = s->sigma_lon_m.value_or(NAN);
      e.sigma_alt_m = s->sigma_alt_m.value_or(NAN);
    } else if (const auto* p = std::get_if<nmea::Pjk>(&d.message)) {
      kind = log::TimeMessageKind::Pjk;
      if (p->fix_valid()) {
        e.grid_north_m = *p->grid_north_m;
        e.grid_east_m = *p->grid_east_m;
        e.grid_height_m = p->height_m.value_or(NAN);
        e.grid_height_is_ellipsoidal = p->height_kind.value_or(nmea::TrimbleHeight::Ellipsoidal) ==
                                       nmea::TrimbleHeight::Ellipsoidal;
      }
    } else if (std::holds_alternative<nmea::Rmc>(d.message)) {
      kind = log::TimeMessageKind::Rmc;
    } else if (std::holds_alternative<nmea::Zda>(d.message)) {
      kind = log::TimeMessageKind::Zda;
    } else if (const auto* k = std::get_if<nmea::Ggk>(&d.message)) {
      kind = log::TimeMessageKind::Ggk;
      if (std::isnan(e.lat_deg) && k->fix_valid()) {
        e.lat_deg = *k->lat_deg;
        e.lon_deg = *k->lon_deg;
        e.h_ellipsoid_m = k->height_ellipsoid_m.value_or(NAN);
      }
    }
    if (kind != log::TimeMessageKind::Other) run_.time_messages.push_back({start, *t, kind});
  }

  void flush() {
    if (cur_) {
      run_.gnss.push_back(*cur_);
      ++run_.nmea.epochs;
    }
    cur_.reset();
  }

  RawRun& run_;
  double char_ns_;
  nmea::Framer framer_;
  HostTime pending_start_;
  std::optional<nmea::Date> last_date_;
  std::optional<GpsTime> reference_;
  std::optional<GnssEpoch> cur_;
};

bool is_nmea_source(const log::Manifest& m, uint16_t id, int& baud) {
  for (const auto& s : m.sources) {
    if (s.id != id) continue;
    if (s.details.is_object() && s.details.contains("baud") && s.details["baud"].is_number_integer())
      baud = s.details["baud"].get<int>();
    return s.kind.find("nmea") != std::string::npos || s.kind.find("gps") != std::string::npos;
  }
  return false;
}

}  // namespace

bool load_run(const std::filesystem::path& dir, RawRun& out, std::string& error,
              const std::function<void(double)>& progress) {
  log::RunReader reader;
  if (!reader.open(dir, error)) return false;
  out.dir = dir;
  out.manifest_ok = reader.manifest_ok();
  out.manifest_error = reader.manifest_error();
  if (out.manifest_ok) out.manifest = reader.manifest();

  std::map<uint16_t, NmeaAssembler> nmea;
  const size_t nfiles = std::max<size_t>(1, reader.segment_files().size());
  uint64_t total = 0;
  uint32_t last_segment = 0;
  log::RecordView v;
  while (reader.next(v)) {
    ++total;
    if (progress && v.segment != last_segment) {
      last_segment = v.segment;
      progress(static_cast<double>(v.segment) / static_cast<double>(nfiles));
    }
    const auto& h = v.header;
    out.records_by_type[std::string(log::type_name(h.type))]++;
    switch (h.type) {
      case log::RecordType::RawBytes: {
        int baud = kDefaultGpsBaud;
        if (!out.manifest_ok || is_nmea_source(out.manifest, h.source, baud)) {
          auto it = nmea.find(h.source);
          if (it == nmea.end())
            it = nmea.emplace(h.source, NmeaAssembler(out, 10.0 * 1e9 / static_cast<double>(baud))).first;
          out.nmea.bytes += v.payload.size();
          it->second.feed(h.host_time, v.payload);
        }
        break;
      }
      case log::RecordType::AdcFrame: {
        log::AdcFrame f;
        if (!log::AdcFrame::decode(v.payload, f)) break;
        if (!out.adc) {
          out.adc = AdcColumns{};
          out.adc->source = h.source;
          out.adc->volts.resize(f.volts.size());
        }
        if (h.source != out.adc->source || f.volts.size() != out.adc->volts.size()) break;
        out.adc->t_host.push_back(h.host_time);
        for (size_t c = 0; c < f.volts.size(); ++c) out.adc->volts[c].push_back(f.volts[c]);
        break;
      }
      case log::RecordType::OdometerSample: {
        log::OdometerSample s;
        if (!log::OdometerSample::decode(v.payload, s) || s.wheels.size() < 2) break;
        if (!out.odometer) {
          out.odometer = OdometerColumns{};
          out.odometer->source = h.source;
        }
        if (h.source != out.odometer->source) break;
        out.odometer->t_host.push_back(h.host_time);
        out.odometer->left.push_back(s.wheels[0]);
        out.odometer->right.push_back(s.wheels[1]);
        break;
      }
      case log::RecordType::PpsEvent: {
        log::PpsEvent e;
        if (!log::PpsEvent::decode(v.payload, e)) break;
        out.pps.push_back({h.host_time, e.source_sequence, e.assert_edge != 0,
                           Duration::from_ns(e.conversion_uncertainty_ns)});
        break;
      }
      case log::RecordType::ClockModel: {
        log::ClockModelState s;
        if (log::ClockModelState::decode(v.payload, s)) out.clock_states.push_back(s);
        break;
      }
      case log::RecordType::Marker: {
        log::Marker m;
        if (log::Marker::decode(v.payload, m)) out.markers.emplace_back(h.host_time, m.text);
        break;
      }
      case log::RecordType::DeviceStatus: {
        log::DeviceStatus s;
        if (log::DeviceStatus::decode(v.payload, s))
          out.device_events.emplace_back(
              h.host_time, (out.manifest_ok ? out.manifest.source_name(h.source) : std::to_string(h.source)) +
                               ": " + std::string(log::device_state_name(s.state)) + " " + s.text);
        break;
      }
      case log::RecordType::Gap: {
        log::Gap g;
        if (log::Gap::decode(v.payload, g)) out.gap_records_lost += g.lost_records;
        break;
      }
      default:
        break;
    }
  }
  for (auto& [id, a] : nmea) a.finish();
  out.read_stats = reader.stats();
  if (progress) progress(1.0);
  if (total == 0) {
    error = dir.string() + ": the run holds no readable records";
    return false;
  }
  return true;
}

}  // namespace trolley::pipeline
