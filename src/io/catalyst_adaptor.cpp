// The Catalyst adaptor (catalyst_adaptor.h) on ParaView 5.11's legacy Catalyst API. The only
// file that includes VTK and ParaView headers.
#include "io/catalyst_adaptor.h"

#include <fmt/format.h>

#include <vtkCPDataDescription.h>
#include <vtkCPInputDataDescription.h>
#include <vtkCPProcessor.h>
#include <vtkCPPythonPipeline.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkIdTypeArray.h>
#include <vtkMPI.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPythonInterpreter.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnsignedIntArray.h>

#include <chrono>
#include <cstring>
#include <filesystem>

#include "core/mpi_check.h"

namespace sph {

namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// All ranks agree: ok on every rank, or the first failing rank's message everywhere.
void shareOutcome(MPI_Comm comm, bool ok, const std::string& msg) {
  int mine = ok ? 1 : 0, all = 0;
  MPI_CHECK(MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, comm));
  if (all) return;
  int rank = 0, size = 1;
  MPI_CHECK(MPI_Comm_rank(comm, &rank));
  MPI_CHECK(MPI_Comm_size(comm, &size));
  // The lowest failing rank's message.
  int candidate = ok ? size : rank, first = 0;
  MPI_CHECK(MPI_Allreduce(&candidate, &first, 1, MPI_INT, MPI_MIN, comm));
  char text[1024] = {0};
  if (rank == first) std::snprintf(text, sizeof text, "%s", msg.c_str());
  MPI_CHECK(MPI_Bcast(text, sizeof text, MPI_CHAR, first, comm));
  throw CatalystError(size > 1 ? fmt::format("{} (rank {} of {})", text, first, size) : text);
}

// A syntax error in a script, found before ParaView loads it: ParaView reports a version-2
// script's errors only at its first execution, and a version-1 script that fails to import
// only on the console. The path reaches Python as hex, so that no quoting can break it.
bool compiles(const std::string& path) {
  std::string hex;
  for (unsigned char ch : path) hex += fmt::format("{:02x}", ch);
  const std::string code = fmt::format(
      "_sph_path = bytes.fromhex('{}').decode('utf-8', 'surrogateescape')\n"
      "with open(_sph_path, 'rb') as _sph_f:\n"
      "    compile(_sph_f.read(), _sph_path, 'exec')\n"
      "del _sph_path, _sph_f\n",
      hex);
  return vtkPythonInterpreter::RunSimpleString(code.c_str()) == 0;
}

template <class Array>
vtkSmartPointer<Array> namedArray(const char* name, int components, vtkIdType n) {
  auto a = vtkSmartPointer<Array>::New();
  a->SetName(name);
  a->SetNumberOfComponents(components);
  a->SetNumberOfTuples(n);
  return a;
}

// One rank's owned particles as a vtkPolyData: points, a vertex cell each, point arrays.
vtkSmartPointer<vtkPolyData> toPolyData(const ParticleStore& s,
                                        const std::vector<std::uint8_t>& surface) {
  const vtkIdType n = vtkIdType(s.size());
  auto pos = namedArray<vtkFloatArray>("position", 3, n);
  auto vel = namedArray<vtkFloatArray>("velocity", 3, n);
  auto rho = namedArray<vtkFloatArray>("density", 1, n);
  auto p = namedArray<vtkFloatArray>("pressure", 1, n);
  auto id = namedArray<vtkUnsignedIntArray>("id", 1, n);
  auto kind = namedArray<vtkUnsignedCharArray>("kind", 1, n);  // 0 fluid, 1 wall
  float* x = pos->GetPointer(0);
  float* v = vel->GetPointer(0);
  for (vtkIdType i = 0; i < n; ++i) {
    x[3 * i] = s.x[i], x[3 * i + 1] = s.y[i], x[3 * i + 2] = s.z[i];
    v[3 * i] = s.vx[i], v[3 * i + 1] = s.vy[i], v[3 * i + 2] = s.vz[i];
    kind->SetValue(i, static_cast<unsigned char>(s.kind[i] & 0xf));
  }
  if (n > 0) {
    std::memcpy(rho->GetPointer(0), s.rho.data(), sizeof(float) * std::size_t(n));
    std::memcpy(p->GetPointer(0), s.p.data(), sizeof(float) * std::size_t(n));
    std::memcpy(id->GetPointer(0), s.id.data(), sizeof(std::uint32_t) * std::size_t(n));
  }
  vtkNew<vtkPoints> points;
  points->SetData(pos);
  // Vertex cells: cell i is point i (offsets 0..n, connectivity 0..n-1).
  vtkNew<vtkIdTypeArray> offsets, connectivity;
  offsets->SetNumberOfTuples(n + 1);
  connectivity->SetNumberOfTuples(n);
  for (vtkIdType i = 0; i < n; ++i) offsets->SetValue(i, i), connectivity->SetValue(i, i);
  offsets->SetValue(n, n);
  vtkNew<vtkCellArray> verts;
  verts->SetData(offsets, connectivity);

  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  pd->SetVerts(verts);
  vtkPointData* d = pd->GetPointData();
  d->AddArray(vel);
  d->AddArray(rho);
  d->AddArray(p);
  d->AddArray(id);
  d->AddArray(kind);
  if (!surface.empty()) {
    auto surf = namedArray<vtkUnsignedCharArray>("surface", 1, n);
    std::memcpy(surf->GetPointer(0), surface.data(), std::size_t(n));
    d->AddArray(surf);
  }
  d->SetActiveScalars("pressure");
  return pd;
}

}  // namespace

struct CatalystAdaptor::Impl {
  MPI_Comm comm = MPI_COMM_NULL;
  vtkSmartPointer<vtkCPProcessor> processor;
  std::string scripts;  // for messages
};

bool CatalystAdaptor::available() { return true; }
std::string CatalystAdaptor::unavailableReason() { return ""; }
std::string CatalystAdaptor::description() {
  return fmt::format("ParaView {} (legacy Catalyst API, Python pipelines)", SPH_PARAVIEW_VERSION);
}

CatalystAdaptor::CatalystAdaptor(const std::vector<std::string>& scripts, MPI_Comm comm,
                                 const std::string& working_dir)
    : m(std::make_unique<Impl>()) {
  m->comm = comm;
  int rank = 0;
  MPI_CHECK(MPI_Comm_rank(comm, &rank));
  std::string msg;
  if (rank == 0) {
    std::error_code ec;
    std::filesystem::create_directories(working_dir, ec);
    if (ec) msg = fmt::format("cannot create the Catalyst folder '{}': {}", working_dir, ec.message());
  }
  shareOutcome(comm, msg.empty(), msg);
  m->processor = vtkSmartPointer<vtkCPProcessor>::New();
  vtkMPICommunicatorOpaqueComm opaque(&m->comm);
  bool ok = m->processor->Initialize(opaque, working_dir.c_str()) != 0;
  shareOutcome(comm, ok, "vtkCPProcessor::Initialize failed");
  for (std::size_t i = 0; i < scripts.size(); ++i) {
    // Version 2 when the script says so in its first line, else a version-1 coprocessing script.
    ok = compiles(scripts[i]);
    vtkSmartPointer<vtkCPPythonPipeline> pipeline;
    if (ok) pipeline = vtkCPPythonPipeline::CreateAndInitializePipeline(scripts[i].c_str(), 1);
    ok = ok && pipeline != nullptr;
    if (ok) m->processor->AddPipeline(pipeline);
    shareOutcome(comm, ok,
                 fmt::format("catalyst.scripts[{}]: the Catalyst script '{}' did not load (its "
                             "Python error is printed above)",
                             i, scripts[i]));
    m->scripts += (i ? ", " : "") + scripts[i];
  }
}

CatalystAdaptor::~CatalystAdaptor() {
  if (m && m->processor) {
    m->processor->Finalize();
    m->processor = nullptr;
  }
}

void CatalystAdaptor::coprocess(long long step, double time, const ParticleStore& owned,
                                const std::vector<std::uint8_t>& surface) {
  const auto t0 = Clock::now();
  vtkNew<vtkCPDataDescription> desc;
  desc->AddInput("input");
  desc->SetTimeData(time, vtkIdType(step));
  bool ok = true;
  double convert = 0;
  // Whether a pipeline wants this step is the scripts' answer (the same on every rank).
  if (m->processor->RequestDataDescription(desc) != 0) {
    const auto c0 = Clock::now();
    vtkSmartPointer<vtkPolyData> grid = toPolyData(owned, surface);
    convert = seconds(c0, Clock::now());
    desc->GetInputDescriptionByName("input")->SetGrid(grid);
    ok = m->processor->CoProcess(desc) != 0;
  }
  const double total = seconds(t0, Clock::now());
  if (m_totals.calls++ == 0) {
    m_totals.first_s = total;
  } else {
    m_totals.convert_s += convert;
    m_totals.coprocess_s += total - convert;
  }
  shareOutcome(m->comm, ok,
               fmt::format("Catalyst: a pipeline of {} failed at step {} (its Python error is "
                           "printed above)",
                           m->scripts, step));
}

}  // namespace sph
