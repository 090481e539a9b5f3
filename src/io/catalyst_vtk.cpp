// The Catalyst plugin (catalyst_plugin.h): ParaView 5.11's legacy Catalyst API behind a C
// interface, built as libsph_catalyst.so and loaded by sph (catalyst_adaptor.cpp) only for
// scenes with [catalyst]. The only file that includes VTK and ParaView headers.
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
#include <cstdio>
#include <cstring>
#include <string>

#include "io/catalyst_plugin.h"

namespace {

struct Handle {
  MPI_Comm comm = MPI_COMM_NULL;
  vtkSmartPointer<vtkCPProcessor> processor;
};

// A syntax error in a script, found before ParaView loads it: ParaView reports a version-2
// script's errors only at its first execution, and a version-1 script that fails to import
// only on the console. The path reaches Python as hex, so that no quoting can break it.
bool compiles(const char* path) {
  std::string hex;
  char byte[3];
  for (const char* c = path; *c; ++c) {
    std::snprintf(byte, sizeof byte, "%02x", static_cast<unsigned char>(*c));
    hex += byte;
  }
  const std::string code =
      "_sph_path = bytes.fromhex('" + hex + "').decode('utf-8', 'surrogateescape')\n"
      "with open(_sph_path, 'rb') as _sph_f:\n"
      "    compile(_sph_f.read(), _sph_path, 'exec')\n"
      "del _sph_path, _sph_f\n";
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

// One rank's owned particles as a vtkPolyData: points, a vertex cell each, point arrays
// velocity, density, pressure, id, kind (0 fluid, 1 wall) and surface (when known).
vtkSmartPointer<vtkPolyData> toPolyData(const SphCatalystParticles& s) {
  const vtkIdType n = vtkIdType(s.n);
  auto pos = namedArray<vtkFloatArray>("position", 3, n);
  auto vel = namedArray<vtkFloatArray>("velocity", 3, n);
  auto rho = namedArray<vtkFloatArray>("density", 1, n);
  auto p = namedArray<vtkFloatArray>("pressure", 1, n);
  auto id = namedArray<vtkUnsignedIntArray>("id", 1, n);
  auto kind = namedArray<vtkUnsignedCharArray>("kind", 1, n);
  float* x = pos->GetPointer(0);
  float* v = vel->GetPointer(0);
  unsigned char* k = kind->GetPointer(0);
  for (vtkIdType i = 0; i < n; ++i) {
    x[3 * i] = s.x[i], x[3 * i + 1] = s.y[i], x[3 * i + 2] = s.z[i];
    v[3 * i] = s.vx[i], v[3 * i + 1] = s.vy[i], v[3 * i + 2] = s.vz[i];
    k[i] = static_cast<unsigned char>(s.kind[i] & 0xf);  // the kind without flag bits
  }
  if (n > 0) {
    std::memcpy(rho->GetPointer(0), s.rho, sizeof(float) * s.n);
    std::memcpy(p->GetPointer(0), s.p, sizeof(float) * s.n);
    std::memcpy(id->GetPointer(0), s.id, sizeof(std::uint32_t) * s.n);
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
  if (s.surface) {
    auto surf = namedArray<vtkUnsignedCharArray>("surface", 1, n);
    if (n > 0) std::memcpy(surf->GetPointer(0), s.surface, s.n);
    d->AddArray(surf);
  }
  d->SetActiveScalars("pressure");
  return pd;
}

}  // namespace

extern "C" {

__attribute__((visibility("default"))) const char* sphCatalystVersion() {
  return SPH_PARAVIEW_VERSION;
}

__attribute__((visibility("default"))) void* sphCatalystCreate(MPI_Comm comm,
                                                               const char* working_dir) {
  auto* h = new Handle;
  h->comm = comm;
  h->processor = vtkSmartPointer<vtkCPProcessor>::New();
  vtkMPICommunicatorOpaqueComm opaque(&h->comm);
  if (h->processor->Initialize(opaque, working_dir) == 0) {
    delete h;
    return nullptr;
  }
  return h;
}

__attribute__((visibility("default"))) int sphCatalystAddScript(void* handle, const char* path) {
  auto* h = static_cast<Handle*>(handle);
  if (!compiles(path)) return 0;
  vtkSmartPointer<vtkCPPythonPipeline> pipeline =
      vtkCPPythonPipeline::CreateAndInitializePipeline(path, 1);
  if (!pipeline) return 0;
  h->processor->AddPipeline(pipeline);
  return 1;
}

__attribute__((visibility("default"))) int sphCatalystCoprocess(
    void* handle, long long step, double time, const SphCatalystParticles* particles,
    double* convert_s) {
  auto* h = static_cast<Handle*>(handle);
  *convert_s = 0;
  vtkNew<vtkCPDataDescription> desc;
  desc->AddInput("input");
  desc->SetTimeData(time, vtkIdType(step));
  // Whether a pipeline wants this step is the scripts' answer (the same on every rank).
  if (h->processor->RequestDataDescription(desc) == 0) return 1;
  const auto c0 = std::chrono::steady_clock::now();
  vtkSmartPointer<vtkPolyData> grid = toPolyData(*particles);
  *convert_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  desc->GetInputDescriptionByName("input")->SetGrid(grid);
  return h->processor->CoProcess(desc) != 0 ? 1 : 0;
}

__attribute__((visibility("default"))) void sphCatalystDestroy(void* handle) {
  auto* h = static_cast<Handle*>(handle);
  if (!h) return;
  h->processor->Finalize();
  delete h;
}

}  // extern "C"
