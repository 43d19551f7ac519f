// trolley-log nmea FILE|-: decodes a raw NMEA byte stream to JSON lines, one object per framed
// sentence (good or bad), with every decoded field. Lines starting with '#' are comments (gpsd
// test logs start with them) and are skipped. A summary goes to stderr.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "drivers/nmea/framer.hpp"
#include "drivers/nmea/sentences.hpp"
#include "tools/trolley-log/command.hpp"

namespace trolley::logtool {
namespace {

using nlohmann::ordered_json;
namespace nm = trolley::nmea;

std::string time_text(const nm::TimeOfDay& t) {
  char buf[40];
  const int64_t s = t.second_ns / 1000000000, ns = t.second_ns % 1000000000;
  int n = std::snprintf(buf, sizeof buf, "%02d:%02d:%02lld", t.hour, t.minute, static_cast<long long>(s));
  if (ns != 0) {
    char frac[16];
    std::snprintf(frac, sizeof frac, ".%09lld", static_cast<long long>(ns));
    size_t len = std::strlen(frac);
    while (len > 2 && frac[len - 1] == '0') frac[--len] = '\0';
    std::snprintf(buf + n, sizeof buf - static_cast<size_t>(n), "%s", frac);
  }
  return buf;
}

std::string date_text(const nm::Date& d) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02d", d.year, d.month, d.day);
  return buf;
}

template <class T>
void put(ordered_json& j, const char* key, const std::optional<T>& v) {
  if (!v) return;
  if constexpr (std::is_same_v<T, char>) j[key] = std::string(1, *v);
  else if constexpr (std::is_same_v<T, uint8_t> || std::is_same_v<T, int8_t>) j[key] = static_cast<int>(*v);
  else j[key] = *v;
}

void put_fields(ordered_json& j, const nm::Message& m) {
  if (auto t = nm::message_time(m)) j["time"] = time_text(*t);
  if (auto d = nm::message_date(m)) j["date"] = date_text(*d);
  if (auto* g = std::get_if<nm::Gga>(&m)) {
    put(j, "lat_deg", g->lat_deg);
    put(j, "lon_deg", g->lon_deg);
    put(j, "quality", g->quality);
    put(j, "satellites", g->satellites);
    put(j, "hdop", g->hdop);
    put(j, "alt_msl_m", g->alt_msl_m);
    put(j, "geoid_sep_m", g->geoid_sep_m);
    put(j, "dgps_age_s", g->dgps_age_s);
    put(j, "dgps_station", g->dgps_station);
    j["fix_valid"] = g->fix_valid();
  } else if (auto* r = std::get_if<nm::Rmc>(&m)) {
    put(j, "status", r->status);
    put(j, "lat_deg", r->lat_deg);
    put(j, "lon_deg", r->lon_deg);
    put(j, "speed_kn", r->speed_kn);
    put(j, "course_true_deg", r->course_true_deg);
    put(j, "magvar_deg", r->magvar_deg);
    put(j, "mode", r->mode);
    put(j, "nav_status", r->nav_status);
    j["fix_valid"] = r->fix_valid();
  } else if (auto* z = std::get_if<nm::Zda>(&m)) {
    put(j, "zone_hours", z->zone_hours);
    put(j, "zone_minutes", z->zone_minutes);
  } else if (auto* s = std::get_if<nm::Gst>(&m)) {
    put(j, "rms_m", s->rms_m);
    put(j, "sigma_major_m", s->sigma_major_m);
    put(j, "sigma_minor_m", s->sigma_minor_m);
    put(j, "orient_deg", s->orient_deg);
    put(j, "sigma_lat_m", s->sigma_lat_m);
    put(j, "sigma_lon_m", s->sigma_lon_m);
    put(j, "sigma_alt_m", s->sigma_alt_m);
  } else if (auto* n = std::get_if<nm::Gns>(&m)) {
    put(j, "lat_deg", n->lat_deg);
    put(j, "lon_deg", n->lon_deg);
    if (n->mode_len) j["mode"] = std::string(n->mode_text());
    put(j, "satellites", n->satellites);
    put(j, "hdop", n->hdop);
    put(j, "alt_msl_m", n->alt_msl_m);
    put(j, "geoid_sep_m", n->geoid_sep_m);
    put(j, "dgps_age_s", n->dgps_age_s);
    put(j, "dgps_station", n->dgps_station);
    put(j, "nav_status", n->nav_status);
    j["fix_valid"] = n->fix_valid();
  } else if (auto* p = std::get_if<nm::Pjk>(&m)) {
    put(j, "grid_north_m", p->grid_north_m);
    put(j, "grid_east_m", p->grid_east_m);
    put(j, "quality", p->quality);
    if (p->quality) j["quality_name"] = std::string(nm::trimble_quality_name(*p->quality));
    put(j, "satellites", p->satellites);
    put(j, "dop", p->dop);
    if (p->height_m) {
      j[p->height_kind == nm::TrimbleHeight::Geoid ? "height_geoid_m" : "height_ellipsoid_m"] = *p->height_m;
    }
    j["fix_valid"] = p->fix_valid();
  } else if (auto* k = std::get_if<nm::Ggk>(&m)) {
    put(j, "lat_deg", k->lat_deg);
    put(j, "lon_deg", k->lon_deg);
    put(j, "quality", k->quality);
    if (k->quality) j["quality_name"] = std::string(nm::trimble_quality_name(*k->quality));
    put(j, "satellites", k->satellites);
    put(j, "dop", k->dop);
    put(j, "height_ellipsoid_m", k->height_ellipsoid_m);
    j["fix_valid"] = k->fix_valid();
  }
}

/// `skipped`: comment bytes not fed to the framer before this frame (none can lie inside it).
void print_frame(const nm::Frame& f, uint64_t skipped) {
  ordered_json j;
  j["offset"] = f.offset + skipped;  // byte offset of the '$' in the input
  j["sentence"] = std::string(f.text);
  j["checksum"] = std::string(nm::frame_status_name(f.status));
  j["trusted"] = f.trusted();
  const bool framed = f.status == nm::FrameStatus::Ok || f.status == nm::FrameStatus::NoChecksum ||
                      f.status == nm::FrameStatus::BadChecksum;
  if (f.status == nm::FrameStatus::BadChecksum) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "checksum mismatch: sentence says %02X, computed %02X", f.checksum_received,
                  f.checksum_computed);
    j["error"] = buf;
  } else if (!framed) {
    j["error"] = f.status == nm::FrameStatus::TooLong     ? "longer than 130 characters"
                 : f.status == nm::FrameStatus::Truncated ? "sentence cut off (new '$' or end of input)"
                 : f.status == nm::FrameStatus::BadCharacter ? "control or non-ASCII byte in sentence"
                                                             : "checksum field not two hex digits";
  } else if (f.status == nm::FrameStatus::NoChecksum) {
    j["warning"] = "no checksum: decoded but not trusted";
  }
  if (framed) {
    const nm::Decoded d = nm::decode(f.text);
    if (!d.talker.empty()) j["talker"] = std::string(d.talker);
    if (!d.vendor.empty()) j["vendor"] = std::string(d.vendor);
    if (!d.type.empty()) j["type"] = std::string(d.type);
    if (!d.ok()) {
      j[j.contains("error") ? "decode_error" : "error"] = "field " + std::to_string(d.field) + ": " + d.reason;
      j["field"] = d.field;
    } else {
      j["decoded"] = d.supported();
      put_fields(j, d.message);
    }
  }
  std::printf("%s\n", j.dump().c_str());
}

int cmd_nmea(const std::string& path) {
  std::FILE* in = path == "-" ? stdin : std::fopen(path.c_str(), "rb");
  if (!in) {
    std::fprintf(stderr, "trolley-log nmea: %s: %s\n", path.c_str(), std::strerror(errno));
    return 1;
  }
  nm::Framer framer;
  bool line_start = true, in_comment = false;
  uint64_t comment_bytes = 0;
  std::vector<unsigned char> buf(65536);
  size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), in)) > 0) {
    for (size_t i = 0; i < n; ++i) {
      const unsigned char c = buf[i];
      if (in_comment || (line_start && c == '#' && !framer.in_sentence())) {
        in_comment = c != '\n';
        line_start = c == '\n';
        ++comment_bytes;
        continue;
      }
      line_start = c == '\n' || c == '\r';
      if (framer.push(c)) print_frame(framer.frame(), comment_bytes);
    }
  }
  const bool read_error = std::ferror(in);
  if (framer.finish()) print_frame(framer.frame(), comment_bytes);
  if (in != stdin) std::fclose(in);
  const auto& c = framer.counters();
  std::fprintf(stderr,
               "trolley-log nmea: %llu bytes, %llu comment bytes, %llu sentences: %llu ok, %llu no checksum, "
               "%llu bad checksum, %llu too long, %llu truncated, %llu bad character; %llu garbage bytes\n",
               static_cast<unsigned long long>(c.bytes + comment_bytes), static_cast<unsigned long long>(comment_bytes),
               static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(c.ok),
               static_cast<unsigned long long>(c.no_checksum), static_cast<unsigned long long>(c.bad_checksum),
               static_cast<unsigned long long>(c.too_long), static_cast<unsigned long long>(c.truncated),
               static_cast<unsigned long long>(c.bad_character), static_cast<unsigned long long>(c.garbage_bytes));
  if (read_error) {
    std::fprintf(stderr, "trolley-log nmea: %s: read error\n", path.c_str());
    return 1;
  }
  return 0;
}

CommandRun nmea_setup(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  app.footer(
      "Decodes a raw NMEA 0183 byte stream (GGA RMC ZDA GST GNS, $PTNL,PJK/GGK) to JSON lines,\n"
      "one object per sentence: offset, sentence, checksum status, talker, type, decoded fields\n"
      "(absent fields are omitted), or \"error\" with a reason. Lines starting with '#' are\n"
      "comments. Trimble PJK/GGK dates are read as mmddyy (Trimble's documentation).");
  app.add_option("FILE", *path, "file to decode, - for stdin")->required();
  return [path] { return cmd_nmea(*path); };
}

}  // namespace

TROLLEY_LOG_COMMAND("nmea", "decode a raw NMEA byte stream to JSON lines", nmea_setup);

}  // namespace trolley::logtool
