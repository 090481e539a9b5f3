// The OpenGL side of a frame (paper 4.3): the field and occupancy 3D textures, the surface
// particles' point buffer, the tight-bounds pass (geometry-shader boxes into entry/exit
// textures), the raycasting pass into an offscreen FBO, and the read-back into an Image.
// Needs a current OpenGL 4.5 core context (EglContext).
// With depth output (scalable compositing, scalable_compositor.h) the FBO has a second colour
// attachment, R32F, with the shader's hit_depth (the first surface crossing's camera distance),
// the field texture may cover a sub-box of the global grid, and rays end at the volume's exit.
// Before each raycast a compute pass (skip_grid.comp.glsl) builds the skip grids of the field
// and the occupancy that the raycast's empty-space skipping reads (RenderSettings::skip_empty);
// the frame is flipped on the GPU, so the read-back lands in the image's row order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "render/gl_util.h"
#include "render/png_io.h"
#include "render/raycast_stats.h"
#include "render/render_settings.h"

namespace sph {

class Raycaster {
 public:
  explicit Raycaster(const RenderSettings& s, bool depth_output = false);
  ~Raycaster();
  Raycaster(const Raycaster&) = delete;
  Raycaster& operator=(const Raycaster&) = delete;

  // (Re)creates the field texture (R32F, field dims) and the occupancy texture (R8) when their
  // sizes change; returns true when a texture was recreated (interop must register again).
  bool setVolume(const FieldGrid& g, const int occ_dims[3]) { return setVolume(g, g, occ_dims); }
  // The same with the field texture over field_box, a box of whole voxels of g (its dims, its
  // origin); rays and the occupancy stay on g.
  bool setVolume(const FieldGrid& g, const FieldGrid& field_box, const int occ_dims[3]);
  void uploadField(const float* values);        // host copy, x fastest
  void uploadOccupancy(const uint8_t* values);  // host copy
  // The point buffer holds at least n points (3 floats each); returns true when reallocated.
  bool reservePoints(std::size_t n);
  void uploadPoints(const float* xyz, std::size_t n);
  void setPointCount(std::size_t n) { m_points = n; }

  GLuint fieldTexture() const { return m_field_tex; }
  GLuint occupancyTexture() const { return m_occ_tex; }
  GLuint pointBuffer() const { return m_vbo; }

  // Draws the frame and reads it back (row 0 = top). Waits for the GPU. With depth output and a
  // non-null depth, also the hit depth per pixel (the same row order).
  Image render(std::vector<float>* depth = nullptr);

  // Count the samples of the following frames (atomic adds in the shader: for statistics, not
  // for timed frames); samples() gives the last frame's.
  void countSamples(bool on) { m_count = on; }
  const RaySamples& samples() const { return m_samples; }
  // The last render()'s passes.
  const RaycastParts& parts() const { return m_parts; }

 private:
  RenderSettings m_s;
  bool m_depth_output = false;
  FieldGrid m_grid{}, m_field_box{};
  int m_field_dims[3] = {0, 0, 0}, m_occ_dims[3] = {0, 0, 0};
  GLuint m_bounds_prog = 0, m_ray_prog = 0;
  GLuint m_field_tex = 0, m_occ_tex = 0, m_env_tex = 0;
  GLuint m_enter_tex = 0, m_exit_tex = 0, m_color_tex = 0, m_hit_tex = 0, m_depth_rb = 0;
  GLuint m_fbo_enter = 0, m_fbo_exit = 0, m_fbo_color = 0;
  GLuint m_flip_tex = 0, m_fbo_flip = 0;  // the frame upside down (row 0 = top) for the read-back
  GLuint m_queries[4] = {0, 0, 0, 0};     // GL_TIMESTAMP before and after the three passes
  GLuint m_vao_points = 0, m_vao_empty = 0, m_vbo = 0;
  std::size_t m_vbo_capacity = 0, m_points = 0;
  // Skip grids (r8ui): two textures each, the passes ping-pong; the result is in [1].
  GLuint m_skip_prog = 0;
  GLuint m_field_skip[2] = {0, 0}, m_occ_skip[2] = {0, 0};
  int m_field_block = 0;  // field voxels per skip cell along each axis
  int m_field_skip_dims[3] = {0, 0, 0}, m_occ_skip_dims[3] = {0, 0, 0};
  GLuint m_count_buf = 0;
  bool m_count = false;
  RaySamples m_samples{};
  RaycastParts m_parts{};

  void buildSkipGrid(GLuint src, const int src_dims[3], int block, float thr, GLuint grid[2],
                     const int dims[3]);
};

}  // namespace sph
