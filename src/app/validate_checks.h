// The error measures of `sph validate` (cmd_validate.cpp): each check turns one run's
// probes.csv into named errors against reference data, plus the curves the plots draw.
//   surge_front   Martin & Moyce 1952 / Koshizuka & Oka 1996: Z = x / a against
//                 T = t sqrt(2 g / a); RMS and max of (Z - Z_ref) / Z_ref over the reference
//                 points with T <= t_max (a = width of fluid[0] along x; the scene's
//                 probes.front_origin must be the column's back wall).
//   hydrostatic   p = rho0 g (H - z) at the scene's pressure probes, time-averaged over the last
//                 part of the run; L2 error sqrt(sum (p - p_ex)^2 / sum p_ex^2).
//   wall_pressure Lobovsky et al. 2014: P = p / (rho0 g H) against T = t sqrt(g / H) at the
//                 sensor probe; first peak against the median and the 2.5-97.5 % band of the
//                 repeats, and the impact time (P first above 0.1) against the median's.
//   basin_level   issue 16, a jet filling a closed basin: the mean of the scene's gauges against
//                 h(t) = (V_out - V_removed - V_air) / A (A the container's inner area; V_out
//                 and V_removed from the run's emitted and removed counts times dx^3, V_air the
//                 jet still falling, Q times the fall time to the surface); max |h_g - h| / h
//                 while filling (t >= t_land + land_margin, pool >= min_depth spacings) and once
//                 the jet has stopped (t >= stop + settle).
// Every check also reports the largest compression max (rho - rho0) / rho0 over the run when the
// scene writes probes.density.
#pragma once

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/scene_config.h"

namespace sph::app {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A CSV file: '#' lines skipped, the first other line is the header.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  // Index of the column whose name is `name` or starts with `name + " ["`; -1 if none.
  int column(const std::string& name) const;
  double number(std::size_t row, int col) const;  // nan where missing or not a number
};
// Throws std::runtime_error naming the file when it cannot be read.
CsvTable readCsv(const std::string& path);

struct Metric {
  std::string name;    // e.g. "front_rms"
  std::string label;   // e.g. "surge front RMS error, T <= 3"
  double value = kNaN;
  std::string unit;    // "%", "1", ...
  double target = kNaN;  // upper bound it should stay under (nan: none)
};

struct CheckSpec {
  std::string check;       // surge_front | hydrostatic | wall_pressure | basin_level
  std::string data;        // reference CSV (absolute path)
  std::string sensors_data;  // wall_pressure: digitised series "sensor,T,P" named like probes
  std::string series;      // surge_front: only this series of the data ("" = all)
  std::string sensor;      // wall_pressure: the probe compared with the percentiles
  double t_max = 3.0;      // surge_front: largest T compared
  double average_from = 0.8;  // hydrostatic: time average over t >= average_from * t_end
  double filter_T = 0.05;  // wall_pressure: width (in T = t sqrt(g/H)) of the moving average
  // basin_level: filling is compared from t_land + land_margin (nan: 2 t_land, t_land the first
  // layer's fall from the nozzle to the floor) while the pool is at least min_depth spacings deep;
  // after the jet, from stop + settle (nan: the last layer's fall to the final level + 0.2 s).
  double land_margin = kNaN;
  double settle = kNaN;
  double min_depth = 4.0;
  double target = kNaN;    // target of the primary error (in its unit)
  double density_target = kNaN;  // target of the max compression (%)
};

struct CheckResult {
  std::vector<Metric> metrics;  // the first is the primary error (error-vs-cost plot)
  // Curve for the quantity plot: header line and rows.
  std::string curve_header;
  std::vector<std::vector<double>> curve;
  std::string note;  // e.g. why a metric is missing
};

// Runs the check on a finished (or failed: partial probes.csv) run. Throws std::runtime_error
// when the probes needed are missing.
CheckResult runCheck(const CheckSpec& spec, const SceneConfig& scene, const CsvTable& probes,
                     const CsvTable& reference);

// Linear interpolation of y(x) on increasing x; nan outside [x.front(), x.back()].
double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at);

// basin_level: what the scene must have (one emitter, a container, at least one gauge); "" when
// it has it, else why not (the suite refuses such a case before running it).
std::string basinSceneProblem(const SceneConfig& scene);
// Time for a particle leaving the nozzle downwards at speed U to fall a height H (g = |gravity|).
double fallTime(double U, double H, double g);

}  // namespace sph::app
