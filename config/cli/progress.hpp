#pragma once
// A progress bar for long work, on stderr when stderr is a terminal (isatty), silent otherwise
// (a file, a pipe, CI), so logs and scripts never see it.
#include <string>
#include <string_view>

namespace trolley::cli {

class ProgressBar {
 public:
  /// Draws only when `enabled` and stderr is a terminal.
  explicit ProgressBar(bool enabled = true);
  ~ProgressBar();  ///< done()
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  /// `fraction` of the work done (clamped to 0..1) in `stage` ("load", "solve", ...). Redraws
  /// only when the shown percentage or the stage changes, so it may be called per record.
  void update(double fraction, std::string_view stage);
  /// Ends the bar's line (once); later updates draw a new bar.
  void done();
  /// True when the bar is drawn at all (stderr is a terminal and it is enabled).
  bool active() const { return on_; }

 private:
  bool on_;
  bool drawn_ = false;
  int percent_ = -1;
  std::string stage_;
};

}  // namespace trolley::cli
