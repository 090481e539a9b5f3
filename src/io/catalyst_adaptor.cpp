// The Catalyst adaptor (catalyst_adaptor.h): loads the plugin libsph_catalyst.so
// (catalyst_plugin.h) at the first use, hands it each call's particles and turns its outcome
// into one answer for all ranks. No VTK here: builds without Catalyst compile this file too.
#include "io/catalyst_adaptor.h"

#include <dlfcn.h>
#include <fmt/format.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "core/mpi_check.h"
#include "io/catalyst_plugin.h"

namespace sph {

namespace {

// The plugin's entry points, loaded once per process.
struct Plugin {
  bool loaded = false;
  std::string path, why;  // the file tried; why it did not load
  SphCatalystVersionFn version = nullptr;
  SphCatalystCreateFn create = nullptr;
  SphCatalystAddScriptFn add_script = nullptr;
  SphCatalystCoprocessFn coprocess = nullptr;
  SphCatalystDestroyFn destroy = nullptr;
};

#ifdef SPH_HAVE_CATALYST
// $SPH_CATALYST_PLUGIN, else libsph_catalyst.so beside the executable, else the build's.
std::string pluginPath() {
  if (const char* env = std::getenv("SPH_CATALYST_PLUGIN"); env && *env) return env;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto beside = exe.parent_path() / "libsph_catalyst.so";
    if (std::filesystem::exists(beside, ec)) return beside.string();
  }
  return SPH_CATALYST_PLUGIN_PATH;
}
#endif

const Plugin& plugin() {
  static const Plugin p = [] {
    Plugin q;
#ifndef SPH_HAVE_CATALYST
    q.why = "this build has no ParaView Catalyst adaptor (configured with SPH_ENABLE_CATALYST=OFF, "
            "or AUTO without ParaView's development files: bash jobs/setup.sh --catalyst, then "
            "reconfigure with -DSPH_ENABLE_CATALYST=ON)";
#else
    q.path = pluginPath();
    // RTLD_GLOBAL: ParaView's Python modules load further VTK libraries that expect the
    // plugin's to be visible.
    void* lib = dlopen(q.path.c_str(), RTLD_NOW | RTLD_GLOBAL);
    if (!lib) {
      const char* e = dlerror();
      q.why = fmt::format("the Catalyst plugin '{}' does not load: {} (is ParaView 5.11 "
                          "installed? bash jobs/setup.sh --catalyst)",
                          q.path, e ? e : "unknown error");
      return q;
    }
    auto sym = [&](const char* name) {
      void* f = dlsym(lib, name);
      if (!f && q.why.empty())
        q.why = fmt::format("the Catalyst plugin '{}' lacks {}", q.path, name);
      return f;
    };
    q.version = reinterpret_cast<SphCatalystVersionFn>(sym(SPH_CATALYST_VERSION_SYMBOL));
    q.create = reinterpret_cast<SphCatalystCreateFn>(sym(SPH_CATALYST_CREATE_SYMBOL));
    q.add_script = reinterpret_cast<SphCatalystAddScriptFn>(sym(SPH_CATALYST_ADD_SCRIPT_SYMBOL));
    q.coprocess = reinterpret_cast<SphCatalystCoprocessFn>(sym(SPH_CATALYST_COPROCESS_SYMBOL));
    q.destroy = reinterpret_cast<SphCatalystDestroyFn>(sym(SPH_CATALYST_DESTROY_SYMBOL));
    q.loaded = q.why.empty();
#endif
    return q;
  }();
  return p;
}

// All ranks agree: ok on every rank, or the lowest failing rank's message everywhere.
void shareOutcome(MPI_Comm comm, bool ok, const std::string& msg) {
  int mine = ok ? 1 : 0, all = 0;
  MPI_CHECK(MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, comm));
  if (all) return;
  int rank = 0, size = 1;
  MPI_CHECK(MPI_Comm_rank(comm, &rank));
  MPI_CHECK(MPI_Comm_size(comm, &size));
  int candidate = ok ? size : rank, first = 0;
  MPI_CHECK(MPI_Allreduce(&candidate, &first, 1, MPI_INT, MPI_MIN, comm));
  char text[1024] = {0};
  if (rank == first) std::snprintf(text, sizeof text, "%s", msg.c_str());
  MPI_CHECK(MPI_Bcast(text, sizeof text, MPI_CHAR, first, comm));
  throw CatalystError(size > 1 ? fmt::format("{} (rank {} of {})", text, first, size) : text);
}

}  // namespace

bool CatalystAdaptor::available() { return plugin().loaded; }

std::string CatalystAdaptor::unavailableReason() { return plugin().why; }

std::string CatalystAdaptor::description() {
  const Plugin& p = plugin();
  if (!p.loaded) return "not available: " + p.why;
  return fmt::format("ParaView {} (legacy Catalyst API, Python pipelines; plugin {})",
                     p.version(), p.path);
}

CatalystAdaptor::CatalystAdaptor(const std::vector<std::string>& scripts, MPI_Comm comm,
                                 const std::string& working_dir)
    : m_comm(comm) {
  const Plugin& p = plugin();
  shareOutcome(comm, p.loaded, p.why);
  std::string msg;
  if (mpiRank(comm) == 0) {
    std::error_code ec;
    std::filesystem::create_directories(working_dir, ec);
    if (ec) msg = fmt::format("cannot create the Catalyst folder '{}': {}", working_dir, ec.message());
  }
  shareOutcome(comm, msg.empty(), msg);
  m_handle = p.create(comm, working_dir.c_str());
  shareOutcome(comm, m_handle != nullptr, "Catalyst: vtkCPProcessor::Initialize failed");
  for (std::size_t i = 0; i < scripts.size(); ++i) {
    shareOutcome(comm, p.add_script(m_handle, scripts[i].c_str()) != 0,
                 fmt::format("catalyst.scripts[{}]: the Catalyst script '{}' did not load (its "
                             "Python error is printed above)",
                             i, scripts[i]));
    m_scripts += (i ? ", " : "") + scripts[i];
  }
}

CatalystAdaptor::~CatalystAdaptor() {
  if (m_handle) plugin().destroy(m_handle);
}

void CatalystAdaptor::coprocess(long long step, double time, const ParticleStore& owned,
                                const std::vector<std::uint8_t>& surface) {
  const auto t0 = std::chrono::steady_clock::now();
  const SphCatalystParticles particles{
      owned.size(),     owned.x.data(),  owned.y.data(), owned.z.data(),
      owned.vx.data(),  owned.vy.data(), owned.vz.data(), owned.rho.data(),
      owned.p.data(),   owned.id.data(), owned.kind.data(),
      surface.size() == owned.size() ? surface.data() : nullptr};
  double convert = 0;
  const bool ok = plugin().coprocess(m_handle, step, time, &particles, &convert) != 0;
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (m_totals.calls++ == 0) {
    m_totals.first_s = total;
  } else {
    m_totals.convert_s += convert;
    m_totals.coprocess_s += total - convert;
  }
  shareOutcome(m_comm, ok,
               fmt::format("Catalyst: a pipeline of {} failed at step {} (its Python error is "
                           "printed above)",
                           m_scripts, step));
}

}  // namespace sph
