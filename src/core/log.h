// Logging (rank 0 prints info; every rank prints errors with its rank) and the progress line.
#pragma once

#include <fmt/format.h>

#include <chrono>
#include <string>

namespace sph {

enum class LogLevel { kQuiet = 0, kInfo = 1, kDebug = 2 };

void setLogLevel(LogLevel level);
LogLevel logLevel();
void logInfo(const std::string& msg);
void logDebug(const std::string& msg);
void logWarn(const std::string& msg);
void logError(const std::string& msg);

// Prints "step N  t = a / b s  dt = ...  particles = ...  steps/s = ...  ETA ..." at most every
// `interval_s` of wall-clock time.
class ProgressLine {
 public:
  explicit ProgressLine(double end_time, double interval_s = 2.0);
  void update(long long step, double time, double dt, std::size_t particles, bool force = false);

 private:
  using Clock = std::chrono::steady_clock;
  double m_end, m_interval;
  Clock::time_point m_start, m_last;
  long long m_last_step = 0;
  bool m_started = false;
};

}  // namespace sph
