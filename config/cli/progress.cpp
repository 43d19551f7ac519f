#include "config/cli/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace trolley::cli {

ProgressBar::ProgressBar(bool enabled) : on_(enabled && isatty(STDERR_FILENO) == 1) {}

ProgressBar::~ProgressBar() { done(); }

void ProgressBar::update(double fraction, std::string_view stage) {
  if (!on_) return;
  const double f = fraction < 0 ? 0 : fraction > 1 ? 1 : fraction;
  const int percent = static_cast<int>(f * 100 + 0.5);
  if (drawn_ && percent == percent_ && stage == stage_) return;
  percent_ = percent;
  stage_.assign(stage);
  constexpr int kWidth = 40;  // characters of the bar; with the text it fits an 80-column line
  const int filled = static_cast<int>(f * kWidth + 0.5);
  std::fprintf(stderr, "\r[%.*s%*s] %3d%% %-16.16s", filled, "########################################",
               kWidth - filled, "", percent, stage_.c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void ProgressBar::done() {
  if (!on_ || !drawn_) return;
  std::fputc('\n', stderr);
  std::fflush(stderr);
  drawn_ = false;
  percent_ = -1;
}

}  // namespace trolley::cli
