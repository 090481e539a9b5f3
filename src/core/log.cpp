#include "core/log.h"

#include <cstdio>

namespace sph {

namespace {
LogLevel g_level = LogLevel::kInfo;
int g_rank = 0;
}

void setLogLevel(LogLevel level) { g_level = level; }
void setLogRanks(int rank, int ranks) { g_rank = ranks > 1 ? rank : 0; }
LogLevel logLevel() { return g_level; }

void logInfo(const std::string& msg) {
  if (g_level >= LogLevel::kInfo) std::fprintf(stdout, "%s\n", msg.c_str()), std::fflush(stdout);
}
void logDebug(const std::string& msg) {
  if (g_level >= LogLevel::kDebug) std::fprintf(stdout, "[debug] %s\n", msg.c_str());
}
void logNotice(const std::string& msg) {
  if (g_level >= LogLevel::kInfo) std::fprintf(stderr, "note: %s\n", msg.c_str());
}
void logWarn(const std::string& msg) { std::fprintf(stderr, "warning: %s\n", msg.c_str()); }
void logError(const std::string& msg) {
  if (g_rank == 0) std::fprintf(stderr, "error: %s\n", msg.c_str());
}

ProgressLine::ProgressLine(double end_time, double interval_s)
    : m_end(end_time), m_interval(interval_s), m_start(Clock::now()), m_last(m_start) {}

void ProgressLine::update(long long step, double time, double dt, std::size_t particles,
                          bool force, long long removed) {
  const auto now = Clock::now();
  const double since = std::chrono::duration<double>(now - m_last).count();
  if (!force && since < m_interval) return;
  const double elapsed = std::chrono::duration<double>(now - m_start).count();
  const double rate = since > 0 ? double(step - m_last_step) / since : 0.0;
  const double eta = (time > 0 && m_end > time) ? elapsed * (m_end - time) / time : 0.0;
  logInfo(fmt::format("step {:>8}  t = {:.4f} / {:.4f} s  dt = {:.3e} s  particles = {}{}  "
                      "steps/s = {:.1f}  ETA {:.0f} s",
                      step, time, m_end, dt, particles,
                      removed >= 0 ? fmt::format(" (removed {})", removed) : std::string(), rate,
                      eta));
  m_last = now;
  m_last_step = step;
}

}  // namespace sph
