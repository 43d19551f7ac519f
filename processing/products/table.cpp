#include "processing/products/table.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace trolley::products {

size_t Table::add(std::string name, std::vector<double> values) {
  names_.push_back(std::move(name));
  cols_.push_back(std::move(values));
  return cols_.size() - 1;
}

std::vector<double>& Table::col(const std::string& name) {
  for (size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == name) return cols_[i];
  throw std::out_of_range("no column " + name);
}
const std::vector<double>& Table::col(const std::string& name) const {
  return const_cast<Table*>(this)->col(name);
}
bool Table::has(const std::string& name) const {
  return std::find(names_.begin(), names_.end(), name) != names_.end();
}

bool Table::write_csv(const std::string& path, std::string& error, int precision) const {
  const size_t n = rows();
  for (size_t i = 0; i < cols_.size(); ++i) {
    if (cols_[i].size() != n) {
      error = "column " + names_[i] + " has " + std::to_string(cols_[i].size()) + " rows, expected " +
              std::to_string(n);
      return false;
    }
  }
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    error = path + ": cannot create";
    return false;
  }
  std::string line;
  for (size_t i = 0; i < names_.size(); ++i) line += (i ? "," : "") + names_[i];
  line += '\n';
  std::fputs(line.c_str(), f);
  // Rows are formatted into one buffer with std::to_chars, which gives exactly printf's "%.*g"
  // text (the standard defines it so) at a fraction of the cost; flushed when nearly full.
  // A field of %.Pg: sign, P digits, point, exponent "e-308": P + 8 chars.
  const size_t kField = static_cast<size_t>(std::max(precision, 1)) + 8;
  const size_t kBuf = std::max<size_t>(size_t{1} << 20, 2 * (cols_.size() * kField + 1));
  std::vector<char> buf(kBuf);
  char* p = buf.data();
  char* const end = buf.data() + kBuf;
  const size_t row_max = cols_.size() * kField + 1;
  for (size_t r = 0; r < n; ++r) {
    if (static_cast<size_t>(end - p) < row_max) {
      std::fwrite(buf.data(), 1, static_cast<size_t>(p - buf.data()), f);
      p = buf.data();
    }
    for (size_t c = 0; c < cols_.size(); ++c) {
      if (c) *p++ = ',';
      const double v = cols_[c][r];
      if (std::isfinite(v)) p = std::to_chars(p, p + kField, v, std::chars_format::general, precision).ptr;
    }
    *p++ = '\n';
  }
  std::fwrite(buf.data(), 1, static_cast<size_t>(p - buf.data()), f);
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) {
    error = path + ": write failed";
    return false;
  }
  return true;
}

std::optional<Table> read_csv(const std::string& path, std::string& error) {
  std::ifstream f(path);
  if (!f) {
    error = path + ": cannot open";
    return std::nullopt;
  }
  std::string line;
  if (!std::getline(f, line)) {
    error = path + ": empty";
    return std::nullopt;
  }
  Table t;
  {
    std::stringstream ss(line);
    std::string name;
    while (std::getline(ss, name, ',')) t.add(name);
  }
  std::vector<std::vector<double>*> cols;
  for (const auto& n : t.names()) cols.push_back(&t.col(n));
  size_t lineno = 1;
  while (std::getline(f, line)) {
    ++lineno;
    if (line.empty()) continue;
    size_t c = 0, start = 0;
    for (;;) {
      const size_t end = line.find(',', start);
      const std::string field = line.substr(start, end == std::string::npos ? std::string::npos : end - start);
      if (c >= cols.size()) {
        error = path + ":" + std::to_string(lineno) + ": too many fields";
        return std::nullopt;
      }
      double v = std::nan("");
      if (!field.empty()) {
        char* stop = nullptr;
        v = std::strtod(field.c_str(), &stop);
        if (stop == field.c_str()) {
          error = path + ":" + std::to_string(lineno) + ": not a number: " + field;
          return std::nullopt;
        }
      }
      cols[c++]->push_back(v);
      if (end == std::string::npos) break;
      start = end + 1;
    }
    if (c != cols.size()) {
      error = path + ":" + std::to_string(lineno) + ": expected " + std::to_string(cols.size()) + " fields";
      return std::nullopt;
    }
  }
  return t;
}

Table resample(const Table& in, const std::string& axis, double step, const std::string& group,
               const std::vector<std::string>& nearest) {
  Table out;
  for (const auto& n : in.names()) out.add(n);
  const auto& x = in.col(axis);
  const size_t n = in.rows();
  const size_t nc = in.columns();
  const std::vector<double>* grp = group.empty() ? nullptr : &in.col(group);
  enum class Kind { Axis, Nearest, Linear };
  std::vector<Kind> kind(nc, Kind::Linear);
  std::vector<const std::vector<double>*> src(nc);
  std::vector<std::vector<double>*> dst(nc);
  for (size_t c = 0; c < nc; ++c) {
    const std::string& name = in.names()[c];
    if (name == axis) kind[c] = Kind::Axis;
    else if (name == group || std::find(nearest.begin(), nearest.end(), name) != nearest.end()) kind[c] = Kind::Nearest;
    src[c] = &in.col(c);
    dst[c] = &out.col(name);
  }

  std::vector<size_t> idx;
  size_t i = 0;
  while (i < n) {
    // One group: rows [i, j) with the same group value.
    size_t j = i;
    while (j < n && (!grp || (*grp)[j] == (*grp)[i])) ++j;
    // Monotonic subsequence in the group's dominant direction.
    idx.clear();
    const bool increasing = x[j - 1] >= x[i];
    for (size_t k = i; k < j; ++k) {
      if (!std::isfinite(x[k])) continue;
      if (idx.empty() || (increasing ? x[k] > x[idx.back()] : x[k] < x[idx.back()])) idx.push_back(k);
    }
    if (idx.size() >= 2) {
      const double lo = std::min(x[idx.front()], x[idx.back()]);
      const double hi = std::max(x[idx.front()], x[idx.back()]);
      const double first = std::ceil(lo / step - 1e-9) * step;
      const long count = static_cast<long>(std::floor((hi - first) / step + 1e-9)) + 1;
      for (size_t c = 0; c < nc; ++c) dst[c]->reserve(dst[c]->size() + static_cast<size_t>(std::max(count, 0L)));
      // The samples xs run in the subsequence's direction, so the bracketing pair [a, a + 1]
      // (the last a <= size - 2 with x[idx[a]] at or before xs, else 0) only moves forward.
      size_t a = 0;
      for (long s = 0; s < count; ++s) {
        const double xs = increasing ? first + static_cast<double>(s) * step
                                     : first + static_cast<double>(count - 1 - s) * step;
        while (a + 2 < idx.size() && (increasing ? x[idx[a + 1]] <= xs : x[idx[a + 1]] >= xs)) ++a;
        const size_t ra = idx[a], rb = idx[a + 1];
        const double xa = x[ra], xb = x[rb];
        const double w = xb != xa ? (xs - xa) / (xb - xa) : 0.0;
        for (size_t c = 0; c < nc; ++c) {
          const auto& v = *src[c];
          double val;
          if (kind[c] == Kind::Axis) val = xs;
          else if (kind[c] == Kind::Nearest) val = w < 0.5 ? v[ra] : v[rb];
          else val = v[ra] + w * (v[rb] - v[ra]);
          dst[c]->push_back(val);
        }
      }
    }
    i = j;
  }
  return out;
}

}  // namespace trolley::products
