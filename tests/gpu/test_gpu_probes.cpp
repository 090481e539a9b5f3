// Probe samples on the device (CudaBackend::sampleProbes, kernels/probes.cu) against the host
// reference (evaluateProbes) on the same particles: the same ProbePartial bit for bit, hence the
// same probes.csv values. Unlike the pair passes there is no tolerance: probes.cu is built
// without FMA contraction and every sum over particles is exact (kernels/probes.cuh).
// Without a usable GPU every test skips, unless SPH_REQUIRE_GPU=1.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"
#include "need_gpu.h"
#include "solver/probes.h"
#include "solver/solver.h"

namespace sph {
namespace {

std::unique_ptr<Backend> gpu() {
  BackendOptions opt;
  opt.gpu_debug = true;  // synchronise and check after every launch
  std::string why;
  auto b = makeCudaBackend(opt, &why);
  if (!b) throw std::runtime_error("makeCudaBackend: " + why);
  return b;
}

// The small dam break of test_gpu_backend.cpp (~10k particles) with every probe kind: wall
// pressure probes on both end walls, a sensor disc (49 points) on the upstream wall, velocity
// and density probes in the water, "fraction" and "highest" gauges (wet and dry), the surge front
// below a height and the density statistics.
SceneConfig probedDamBreak(std::vector<std::string> extra = {}) {
  std::vector<std::string> sets = {"particles.spacing=0.04",
                                   "output.interval=0",
                                   "container.max=[0.8, 0.6, 0.85]",
                                   "domain.min=[-0.2, -0.2, -0.2]",
                                   "domain.max=[1.0, 0.8, 1.2]",
                                   "probes.surge_front=true",
                                   "probes.density=true",
                                   "probes.front_max_height=0.2",
                                   "probe[0].name=\"down\"",
                                   "probe[0].position=[0.8, 0.3, 0.02]",
                                   "probe[1].name=\"up\"",
                                   "probe[1].position=[0.0, 0.3, 0.1]",
                                   "probe[2].name=\"disc\"",
                                   "probe[2].position=[0.0, 0.3, 0.3]",
                                   "probe[2].diameter=0.16",
                                   "probe[3].name=\"u\"",
                                   "probe[3].position=[0.3, 0.3, 0.2]",
                                   "probe[3].quantity=\"velocity\"",
                                   "probe[4].name=\"r\"",
                                   "probe[4].position=[0.2, 0.3, 0.4]",
                                   "probe[4].quantity=\"density\"",
                                   "gauge[0].name=\"wave\"",
                                   "gauge[0].x=0.2",
                                   "gauge[0].y=0.3",
                                   "gauge[1].name=\"top\"",
                                   "gauge[1].x=0.2",
                                   "gauge[1].y=0.3",
                                   "gauge[1].method=\"highest\"",
                                   "gauge[2].name=\"far\"",
                                   "gauge[2].x=0.7",
                                   "gauge[2].y=0.3",
                                   "gauge[3].name=\"fartop\"",
                                   "gauge[3].x=0.7",
                                   "gauge[3].y=0.3",
                                   "gauge[3].method=\"highest\""};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return loadScene(std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml", sets);
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Everything of the two partials equal; maxima bit for bit, but for the sign of a zero (the
// device cannot tell which of -0 and +0 came first; see orderedBits).
void expectSamePartial(const ProbePartial& dev, const ProbePartial& host, bool any_terms = true) {
  ASSERT_EQ(dev.terms.size(), host.terms.size());
  std::size_t terms = 0;
  for (std::size_t k = 0; k < dev.terms.size(); ++k) {
    ASSERT_EQ(dev.terms[k].size(), host.terms[k].size()) << "sample point " << k;
    for (std::size_t t = 0; t < dev.terms[k].size(); ++t) {
      const auto &a = dev.terms[k][t], &b = host.terms[k][t];
      EXPECT_EQ(a.id, b.id) << "point " << k << " term " << t;
      EXPECT_TRUE(sameBits(a.w, b.w) && sameBits(a.q[0], b.q[0]) && sameBits(a.q[1], b.q[1]) &&
                  sameBits(a.q[2], b.q[2]))
          << "point " << k << " id " << a.id << ": w " << a.w << " vs " << b.w;
    }
    terms += dev.terms[k].size();
  }
  ASSERT_EQ(dev.maxima.size(), host.maxima.size());
  for (std::size_t m = 0; m < dev.maxima.size(); ++m)
    EXPECT_TRUE(sameBits(dev.maxima[m], host.maxima[m]) ||
                (dev.maxima[m] == 0 && host.maxima[m] == 0))
        << "maximum " << m << ": " << dev.maxima[m] << " vs " << host.maxima[m];
  EXPECT_EQ(dev.fraction, host.fraction);
  EXPECT_EQ(dev.dev_sum_fixed, host.dev_sum_fixed);
  EXPECT_EQ(dev.fluid_count, host.fluid_count);
  EXPECT_EQ(dev.fluid_all, host.fluid_all);
  if (any_terms) {
    EXPECT_GT(terms, 0u);
  }
}

void expectSameValues(const ProbeSet& set, const std::vector<double>& a,
                      const std::vector<double>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k)
    EXPECT_TRUE(sameBits(a[k], b[k])) << set.columns()[k] << ": " << a[k] << " vs " << b[k];
}

TEST(GpuProbes, SampleEqualsHostReferenceOnDamBreak) {
  SPH_NEED_GPU();
  const SceneConfig cfg = probedDamBreak();
  Scene scene = buildScene(cfg);
  const ProbeSet set(cfg, scene.phys);
  Simulation sim(std::move(scene), gpu(), 64);
  sim.initialise();
  for (int s = 0; s < 60; ++s) sim.step();  // the column is collapsing, the front running
  Backend& b = sim.backend();
  const ProbePartial dev = set.evaluateLocal(b);
  const ParticleStore snap = sim.snapshot();
  const ProbePartial host = set.evaluateLocal(snap);
  ASSERT_NO_FATAL_FAILURE(expectSamePartial(dev, host));
  const auto v_dev = set.finish(dev), v_host = set.finish(host);
  expectSameValues(set, v_dev, v_host);
  for (std::size_t k = 0; k < v_dev.size(); ++k)
    std::printf("    %-26s %.9g\n", set.columns()[k].c_str(), v_dev[k]);
  // Only the sample's words and terms cross PCIe: a second sample (the query is on the device
  // already) copies 8 bytes a word and 40 a term.
  const auto before = b.transferBytes();
  const ProbePartial again = set.evaluateLocal(b);
  ASSERT_NO_FATAL_FAILURE(expectSamePartial(again, host));
  std::size_t terms = 0;
  for (const auto& t : host.terms) terms += t.size();
  const std::size_t words = host.maxima.size() + host.fraction.size() + 4;
  const auto it = before.find("probes");
  ASSERT_NE(it, before.end()) << "the first sample's copies are counted";
  const std::uint64_t copied = b.transferBytes()["probes"] - it->second;
  EXPECT_EQ(copied, 8 * words + sizeof(ProbeRow) * terms);
  // (At this size the 49-point disc's terms are a sizeable part of the small state; at 1M
  // particles a sample is about a thousandth of it: sph bench.)
  std::printf("    per sample: %zu words + %zu terms = %llu bytes (a snapshot: %llu bytes)\n",
              words, terms, (unsigned long long)copied, 44ull * snap.size());
}

TEST(GpuProbes, ManyBulkPointsGrowTheRowsAndStayExact) {
  // 50 velocity probes deep in the column (about 58 terms each): more terms than the first row
  // buffer holds (32 a point), so the first sample runs again with room for all; the result is
  // the same.
  SPH_NEED_GPU();
  std::vector<std::string> extra;
  for (int k = 0; k < 50; ++k) {
    const std::string p = "probe[" + std::to_string(5 + k) + "].";
    extra.insert(extra.end(), {p + "name=\"b" + std::to_string(k) + "\"",
                               p + "position=[" + std::to_string(0.1 + 0.05 * (k % 5)) + ", " +
                                   std::to_string(0.2 + 0.05 * (k / 5 % 5)) + ", " +
                                   std::to_string(0.3 + 0.2 * (k / 25)) + "]",
                               p + "quantity=\"velocity\""});
  }
  const SceneConfig cfg = probedDamBreak(extra);
  Scene scene = buildScene(cfg);
  const ProbeSet set(cfg, scene.phys);
  Simulation sim(std::move(scene), gpu(), 64);
  sim.initialise();
  for (int s = 0; s < 5; ++s) sim.step();
  const ProbePartial host = set.evaluateLocal(sim.snapshot());
  std::size_t terms = 0;
  for (const auto& t : host.terms) terms += t.size();
  EXPECT_GT(terms, 32 * set.query().points.size() + 64) << "the test must overflow the rows";
  std::printf("    %zu sample points, %zu terms\n", set.query().points.size(), terms);
  for (int rep = 0; rep < 2; ++rep) {
    const ProbePartial dev = set.evaluateLocal(sim.backend());
    ASSERT_NO_FATAL_FAILURE(expectSamePartial(dev, host));
    expectSameValues(set, set.finish(dev), set.finish(host));
  }
}

TEST(GpuProbes, NoParticlesGiveTheEmptyPartial) {
  SPH_NEED_GPU();
  const SceneConfig cfg = probedDamBreak();
  const Scene scene = buildScene(cfg);
  const ProbeSet set(cfg, scene.phys);
  auto b = gpu();
  b->setParams(scene.phys, scene.surf);
  b->upload(ParticleStore{});
  ASSERT_NO_FATAL_FAILURE(
      expectSamePartial(set.evaluateLocal(*b), set.evaluateLocal(ParticleStore{}), false));
}

}  // namespace
}  // namespace sph
