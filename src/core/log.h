// Logging and the progress line. Under mpirun, errors (logError) print on rank 0 only: every
// call site reports a decision that all ranks share (a scene or option error, an all-reduced
// failure), so one message is enough; a failure of one rank alone goes up as an exception,
// which main() prints on that rank with its rank number. Warnings print on every rank.
#pragma once

#include <fmt/format.h>

#include <chrono>
#include <string>

namespace sph {

enum class LogLevel { kQuiet = 0, kInfo = 1, kDebug = 2 };

void setLogLevel(LogLevel level);
// This process's MPI rank and the number of ranks (main() sets them once after MPI_Init).
void setLogRanks(int rank, int ranks);
LogLevel logLevel();
void logInfo(const std::string& msg);
void logDebug(const std::string& msg);
void logWarn(const std::string& msg);
// A notice about how the run was set up that is not its result (e.g. the CPU fallback): stderr,
// so that stdout stays the run's own output; silenced by -q like logInfo.
void logNotice(const std::string& msg);
void logError(const std::string& msg);

// Prints "step N  t = a / b s  dt = ...  particles = ...  steps/s = ...  ETA ..." at most every
// `interval_s` of wall-clock time.
class ProgressLine {
 public:
  explicit ProgressLine(double end_time, double interval_s = 2.0);
  // removed >= 0 (open scenes): also the fluid particles removed so far (domain.outflow).
  void update(long long step, double time, double dt, std::size_t particles, bool force = false,
              long long removed = -1);

 private:
  using Clock = std::chrono::steady_clock;
  double m_end, m_interval;
  Clock::time_point m_start, m_last;
  long long m_last_step = 0;
  bool m_started = false;
};

}  // namespace sph
