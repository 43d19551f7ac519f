#pragma once
// Column tables for products: named double columns of equal length, written as CSV with the
// column names as header. NaN is written as an empty field (a value that does not exist, e.g. a
// sigma of a state that was not estimated), never as "nan".
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace trolley::products {

class Table {
 public:
  /// Adds a column; all columns must end with the same length. Returns its index.
  size_t add(std::string name, std::vector<double> values = {});
  std::vector<double>& col(const std::string& name);
  const std::vector<double>& col(const std::string& name) const;
  bool has(const std::string& name) const;
  const std::vector<std::string>& names() const { return names_; }
  size_t rows() const { return cols_.empty() ? 0 : cols_.front().size(); }
  size_t columns() const { return cols_.size(); }
  const std::vector<double>& col(size_t i) const { return cols_[i]; }

  /// Writes CSV (comma, '\n', header line). `precision` significant digits per column default;
  /// returns false with `error` on an I/O failure or columns of unequal length.
  bool write_csv(const std::string& path, std::string& error, int precision = 12) const;

 private:
  std::vector<std::string> names_;
  std::vector<std::vector<double>> cols_;
};

/// Reads a CSV written by write_csv (or the simulator's truth file): header names, numeric
/// fields, empty = NaN. nullopt with `error` on malformed input.
std::optional<Table> read_csv(const std::string& path, std::string& error);

/// Resamples every column of `in` at equidistant values of the monotonic column `axis`
/// (e.g. chainage_m) with spacing `step`, by linear interpolation; rows are grouped by the
/// column `group` (e.g. pass) when non-empty, each group resampled on its own axis range
/// (aligned to multiples of `step`). Rows whose axis is not strictly monotonic within a group
/// are skipped. Columns named in `nearest` (flags, classes) take the nearest value instead.
Table resample(const Table& in, const std::string& axis, double step, const std::string& group,
               const std::vector<std::string>& nearest = {});

}  // namespace trolley::products
