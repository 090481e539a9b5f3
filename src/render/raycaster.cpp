#include "render/raycaster.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "render/shaders_embedded.h"

namespace sph {

namespace {

struct V3 {
  float x, y, z;
};
V3 sub(const float* a, const float* b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
float dot3(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 normalise(V3 a) {
  const float l = std::sqrt(dot3(a, a));
  return {a.x / l, a.y / l, a.z / l};
}

GLuint makeTexture2D(GLenum internal, int w, int h, GLenum filter) {
  GLuint t = 0;
  glCreateTextures(GL_TEXTURE_2D, 1, &t);
  glTextureStorage2D(t, 1, internal, w, h);
  glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, filter);
  glTextureParameteri(t, GL_TEXTURE_MAG_FILTER, filter);
  glTextureParameteri(t, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(t, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return t;
}

GLuint makeTexture3D(GLenum internal, const int d[3], GLenum filter) {
  GLuint t = 0;
  glCreateTextures(GL_TEXTURE_3D, 1, &t);
  glTextureStorage3D(t, 1, internal, d[0], d[1], d[2]);
  glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, filter);
  glTextureParameteri(t, GL_TEXTURE_MAG_FILTER, filter);
  for (GLenum w : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    glTextureParameteri(t, w, GL_CLAMP_TO_EDGE);
  return t;
}

// Skip cells (skip_grid.comp.glsl): about an occupancy cell (1.5 spacings) of field voxels, and
// one occupancy cell. Smaller cells hug the surface closer (the Chebyshev distance, up to 15
// cells, still gives long skips) but cost more to build: on the bench's 1M column at 128^3
// (0.75 spacings a voxel), 4 voxels a cell left 48 field samples per ray, 2 left 41 (of 254).
constexpr int kOccSkipBlock = 1;

int fieldSkipBlock(const FieldGrid& field_box, float occupancy_cell) {
  const float voxel = std::max({field_box.voxel[0], field_box.voxel[1], field_box.voxel[2]});
  return std::clamp(int(std::lround(occupancy_cell / voxel)), 1, 8);
}

void skipDims(const int src[3], int block, int out[3]) {
  for (int a = 0; a < 3; ++a) out[a] = (src[a] + block - 1) / block;
}

}  // namespace

Raycaster::Raycaster(const RenderSettings& s, bool depth_output)
    : m_s(s), m_depth_output(depth_output) {
  m_bounds_prog = gl::buildProgram({{GL_VERTEX_SHADER, "bounds.vert.glsl", shaders::k_bounds_vert_glsl},
                                    {GL_GEOMETRY_SHADER, "bounds.geom.glsl", shaders::k_bounds_geom_glsl},
                                    {GL_FRAGMENT_SHADER, "bounds.frag.glsl", shaders::k_bounds_frag_glsl}});
  m_ray_prog = gl::buildProgram({{GL_VERTEX_SHADER, "fullscreen.vert.glsl", shaders::k_fullscreen_vert_glsl},
                                 {GL_FRAGMENT_SHADER, "raycast.frag.glsl", shaders::k_raycast_frag_glsl}});
  m_skip_prog = gl::buildProgram(
      {{GL_COMPUTE_SHADER, "skip_grid.comp.glsl", shaders::k_skip_grid_comp_glsl}});
  glCreateBuffers(1, &m_count_buf);
  glNamedBufferStorage(m_count_buf, 8 * sizeof(GLuint), nullptr, GL_DYNAMIC_STORAGE_BIT);
  const int w = s.width, h = s.height;
  m_enter_tex = makeTexture2D(GL_R32F, w, h, GL_NEAREST);
  m_exit_tex = makeTexture2D(GL_R32F, w, h, GL_NEAREST);
  m_color_tex = makeTexture2D(GL_RGBA8, w, h, GL_NEAREST);
  glCreateRenderbuffers(1, &m_depth_rb);
  glNamedRenderbufferStorage(m_depth_rb, GL_DEPTH_COMPONENT32F, w, h);
  auto fbo = [&](GLuint color, bool depth) {
    GLuint f = 0;
    glCreateFramebuffers(1, &f);
    glNamedFramebufferTexture(f, GL_COLOR_ATTACHMENT0, color, 0);
    if (depth) glNamedFramebufferRenderbuffer(f, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, m_depth_rb);
    if (glCheckNamedFramebufferStatus(f, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("OpenGL: offscreen framebuffer incomplete");
    return f;
  };
  m_fbo_enter = fbo(m_enter_tex, true);
  m_fbo_exit = fbo(m_exit_tex, true);
  m_fbo_color = fbo(m_color_tex, false);
  m_flip_tex = makeTexture2D(GL_RGBA8, w, h, GL_NEAREST);
  m_fbo_flip = fbo(m_flip_tex, false);
  glCreateQueries(GL_TIMESTAMP, 4, m_queries);
  if (m_depth_output) {
    m_hit_tex = makeTexture2D(GL_R32F, w, h, GL_NEAREST);
    glNamedFramebufferTexture(m_fbo_color, GL_COLOR_ATTACHMENT1, m_hit_tex, 0);
    const GLenum bufs[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    glNamedFramebufferDrawBuffers(m_fbo_color, 2, bufs);
    if (glCheckNamedFramebufferStatus(m_fbo_color, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("OpenGL: offscreen framebuffer with hit depth incomplete");
  }
  glCreateVertexArrays(1, &m_vao_points);
  glCreateVertexArrays(1, &m_vao_empty);
  if (s.environment != "sky") {
    const Image env = readPng(s.environment);
    m_env_tex = makeTexture2D(GL_RGBA8, env.width, env.height, GL_LINEAR);
    glTextureParameteri(m_env_tex, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTextureSubImage2D(m_env_tex, 0, 0, 0, env.width, env.height, GL_RGBA, GL_UNSIGNED_BYTE,
                        env.rgba.data());
  } else {
    m_env_tex = makeTexture2D(GL_RGBA8, 1, 1, GL_NEAREST);
  }
  gl::check("Raycaster setup");
}

Raycaster::~Raycaster() {
  GLuint tex[] = {m_field_tex, m_occ_tex,   m_env_tex, m_enter_tex,
                  m_exit_tex,  m_color_tex, m_flip_tex};
  glDeleteTextures(7, tex);
  if (m_hit_tex) glDeleteTextures(1, &m_hit_tex);
  glDeleteRenderbuffers(1, &m_depth_rb);
  GLuint fbos[] = {m_fbo_enter, m_fbo_exit, m_fbo_color, m_fbo_flip};
  glDeleteFramebuffers(4, fbos);
  glDeleteQueries(4, m_queries);
  GLuint vaos[] = {m_vao_points, m_vao_empty};
  glDeleteVertexArrays(2, vaos);
  if (m_vbo) glDeleteBuffers(1, &m_vbo);
  GLuint skip[] = {m_field_skip[0], m_field_skip[1], m_occ_skip[0], m_occ_skip[1]};
  glDeleteTextures(4, skip);  // zeros are ignored
  glDeleteBuffers(1, &m_count_buf);
  glDeleteProgram(m_bounds_prog);
  glDeleteProgram(m_ray_prog);
  glDeleteProgram(m_skip_prog);
}

bool Raycaster::setVolume(const FieldGrid& g, const FieldGrid& field_box, const int occ_dims[3]) {
  m_grid = g;
  m_field_box = field_box;
  const int* fd = field_box.dims;
  bool changed = false;
  if (!m_field_tex || !std::equal(fd, fd + 3, m_field_dims)) {
    if (m_field_tex) glDeleteTextures(1, &m_field_tex);
    m_field_tex = makeTexture3D(GL_R32F, fd, GL_LINEAR);
    std::copy(fd, fd + 3, m_field_dims);
    changed = true;
  }
  // The field box's voxel follows the surface's box, so the block may change on its own.
  const int block = fieldSkipBlock(field_box, m_s.occupancy_cell);
  int skip_dims[3];
  skipDims(fd, block, skip_dims);
  if (!m_field_skip[0] || !std::equal(skip_dims, skip_dims + 3, m_field_skip_dims)) {
    std::copy(skip_dims, skip_dims + 3, m_field_skip_dims);
    glDeleteTextures(2, m_field_skip);
    for (GLuint& t : m_field_skip) t = makeTexture3D(GL_R8UI, m_field_skip_dims, GL_NEAREST);
  }
  m_field_block = block;
  if (!m_occ_tex || !std::equal(occ_dims, occ_dims + 3, m_occ_dims)) {
    if (m_occ_tex) glDeleteTextures(1, &m_occ_tex);
    m_occ_tex = makeTexture3D(GL_R8, occ_dims, GL_NEAREST);
    std::copy(occ_dims, occ_dims + 3, m_occ_dims);
    changed = true;
    skipDims(occ_dims, kOccSkipBlock, m_occ_skip_dims);
    glDeleteTextures(2, m_occ_skip);
    for (GLuint& t : m_occ_skip) t = makeTexture3D(GL_R8UI, m_occ_skip_dims, GL_NEAREST);
  }
  gl::check("Raycaster::setVolume");
  return changed;
}

void Raycaster::uploadField(const float* values) {
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(m_field_tex, 0, 0, 0, 0, m_field_dims[0], m_field_dims[1], m_field_dims[2],
                      GL_RED, GL_FLOAT, values);
  gl::check("upload of the distance field");
}

void Raycaster::uploadOccupancy(const uint8_t* values) {
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(m_occ_tex, 0, 0, 0, 0, m_occ_dims[0], m_occ_dims[1], m_occ_dims[2], GL_RED,
                      GL_UNSIGNED_BYTE, values);
  gl::check("upload of the occupancy grid");
}

bool Raycaster::reservePoints(std::size_t n) {
  if (m_vbo && n <= m_vbo_capacity) return false;
  if (m_vbo) glDeleteBuffers(1, &m_vbo);
  m_vbo_capacity = std::max<std::size_t>(n + n / 4, 1024);
  glCreateBuffers(1, &m_vbo);
  glNamedBufferStorage(m_vbo, GLsizeiptr(m_vbo_capacity * 3 * sizeof(float)), nullptr,
                       GL_DYNAMIC_STORAGE_BIT);
  glVertexArrayVertexBuffer(m_vao_points, 0, m_vbo, 0, 3 * sizeof(float));
  glEnableVertexArrayAttrib(m_vao_points, 0);
  glVertexArrayAttribFormat(m_vao_points, 0, 3, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribBinding(m_vao_points, 0, 0);
  gl::check("Raycaster::reservePoints");
  return true;
}

void Raycaster::uploadPoints(const float* xyz, std::size_t n) {
  reservePoints(n);
  if (n) glNamedBufferSubData(m_vbo, 0, GLsizeiptr(n * 3 * sizeof(float)), xyz);
  m_points = n;
}

void Raycaster::buildSkipGrid(GLuint src, const int src_dims[3], int block, float thr,
                              GLuint grid[2], const int dims[3]) {
  const GLuint P = m_skip_prog;
  glUseProgram(P);
  glBindTextureUnit(0, src);
  glUniform1i(gl::uniform(P, "src"), 0);
  glUniform3i(gl::uniform(P, "src_dims"), src_dims[0], src_dims[1], src_dims[2]);
  glUniform1i(gl::uniform(P, "block"), block);
  glUniform1f(gl::uniform(P, "thr"), thr);
  glUniform3i(gl::uniform(P, "dims"), dims[0], dims[1], dims[2]);
  const GLuint gx = GLuint(dims[0] + 3) / 4, gy = GLuint(dims[1] + 3) / 4;
  const GLuint gz = GLuint(dims[2] + 3) / 4;
  // Free flags into grid[0], then the distance along x (into grid[1]), y (grid[0]), z (grid[1]).
  for (int pass = 0; pass < 4; ++pass) {
    const GLuint in = grid[pass % 2 == 1 ? 0 : 1], out = grid[pass % 2 == 1 ? 1 : 0];
    glBindImageTexture(0, in, 0, GL_TRUE, 0, GL_READ_ONLY, GL_R8UI);
    glBindImageTexture(1, out, 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R8UI);
    glUniform1i(gl::uniform(P, "pass"), pass == 0 ? 0 : 1);
    glUniform3i(gl::uniform(P, "axis"), pass == 1, pass == 2, pass == 3);
    glDispatchCompute(gx, gy, gz);
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
  }
}

Image Raycaster::render(std::vector<float>* depth) {
  const int w = m_s.width, h = m_s.height;
  glQueryCounter(m_queries[0], GL_TIMESTAMP);
  if (m_s.skip_empty) {
    // In air a free cell is one where no sample can take colour (the transfer function is zero
    // from iso + edge up) or cross the surface (below iso); the margin covers the filtering's
    // rounding. Inside the water, one where every look-ahead reads occupied.
    buildSkipGrid(m_field_tex, m_field_dims, m_field_block, (m_s.iso + m_s.edge) * 1.001f,
                  m_field_skip, m_field_skip_dims);
    buildSkipGrid(m_occ_tex, m_occ_dims, kOccSkipBlock, 0.0f, m_occ_skip, m_occ_skip_dims);
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
  }
  glQueryCounter(m_queries[1], GL_TIMESTAMP);
  // Camera basis and the view-projection matrix (column-major) for the bounds pass.
  const V3 f = normalise(sub(m_s.cam_target, m_s.cam_pos));
  const V3 up0{m_s.cam_up[0], m_s.cam_up[1], m_s.cam_up[2]};
  const V3 r = normalise(cross(f, up0));
  const V3 u = cross(r, f);
  const float tan_half = std::tan(0.5f * m_s.fov_deg * 3.14159265f / 180.0f);
  const float aspect = float(w) / float(h);
  const V3 e{m_s.cam_pos[0], m_s.cam_pos[1], m_s.cam_pos[2]};
  const float zn = 0.01f, zf = 100.0f;
  const float sx = 1.0f / (tan_half * aspect), sy = 1.0f / tan_half;
  const float A = -(zf + zn) / (zf - zn), B = -2.0f * zf * zn / (zf - zn);
  // rows of view: r, u, -f with translation
  const float view[3][4] = {{r.x, r.y, r.z, -dot3(r, e)},
                            {u.x, u.y, u.z, -dot3(u, e)},
                            {-f.x, -f.y, -f.z, dot3(f, e)}};
  float vp[16];  // column-major
  for (int c = 0; c < 4; ++c) {
    vp[c * 4 + 0] = sx * view[0][c];
    vp[c * 4 + 1] = sy * view[1][c];
    vp[c * 4 + 2] = A * view[2][c] + (c == 3 ? B : 0.0f);
    vp[c * 4 + 3] = -view[2][c];
  }
  glViewport(0, 0, w, h);
  const bool bounds = m_s.particle_bounds && m_points > 0;
  if (bounds) {
    glUseProgram(m_bounds_prog);
    glUniformMatrix4fv(gl::uniform(m_bounds_prog, "view_proj"), 1, GL_FALSE, vp);
    glUniform1f(gl::uniform(m_bounds_prog, "box_r"), m_grid.r);
    glUniform3f(gl::uniform(m_bounds_prog, "cam_pos"), e.x, e.y, e.z);
    glBindVertexArray(m_vao_points);
    glEnable(GL_DEPTH_TEST);
    glDisable(GL_CULL_FACE);
    const float far_t[4] = {1e30f, 0, 0, 0}, zero[4] = {0, 0, 0, 0};
    // Entry: nearest box surface.
    glBindFramebuffer(GL_FRAMEBUFFER, m_fbo_enter);
    glClearNamedFramebufferfv(m_fbo_enter, GL_COLOR, 0, far_t);
    glClearDepth(1.0);
    glClear(GL_DEPTH_BUFFER_BIT);
    glDepthFunc(GL_LESS);
    glDrawArrays(GL_POINTS, 0, GLsizei(m_points));
    // Exit: farthest box surface.
    glBindFramebuffer(GL_FRAMEBUFFER, m_fbo_exit);
    glClearNamedFramebufferfv(m_fbo_exit, GL_COLOR, 0, zero);
    glClearDepth(0.0);
    glClear(GL_DEPTH_BUFFER_BIT);
    glDepthFunc(GL_GREATER);
    glDrawArrays(GL_POINTS, 0, GLsizei(m_points));
    glDisable(GL_DEPTH_TEST);
    glClearDepth(1.0);
    glDepthFunc(GL_LESS);
  }
  glQueryCounter(m_queries[2], GL_TIMESTAMP);
  glBindFramebuffer(GL_FRAMEBUFFER, m_fbo_color);
  glUseProgram(m_ray_prog);
  const GLuint P = m_ray_prog;
  glBindTextureUnit(0, m_field_tex);
  glBindTextureUnit(1, m_occ_tex);
  glBindTextureUnit(2, m_enter_tex);
  glBindTextureUnit(3, m_exit_tex);
  glBindTextureUnit(4, m_env_tex);
  glUniform1i(gl::uniform(P, "field"), 0);
  glUniform1i(gl::uniform(P, "occupancy"), 1);
  glUniform1i(gl::uniform(P, "ray_enter"), 2);
  glUniform1i(gl::uniform(P, "ray_exit"), 3);
  glUniform1i(gl::uniform(P, "env_map"), 4);
  glUniform1i(gl::uniform(P, "use_bounds"), bounds ? 1 : 0);
  glUniform1i(gl::uniform(P, "bounds_exit"), m_depth_output ? 0 : 1);
  glUniform1i(gl::uniform(P, "env_mode"), m_s.environment == "sky" ? 0 : 1);
  glUniform3f(gl::uniform(P, "cam_pos"), e.x, e.y, e.z);
  glUniform3f(gl::uniform(P, "cam_forward"), f.x, f.y, f.z);
  glUniform3f(gl::uniform(P, "cam_right"), r.x, r.y, r.z);
  glUniform3f(gl::uniform(P, "cam_up"), u.x, u.y, u.z);
  glUniform1f(gl::uniform(P, "tan_half_fov"), tan_half);
  glUniform1f(gl::uniform(P, "aspect"), aspect);
  float size[3], fsize[3], longest = 0;
  const FieldGrid& fb = m_field_box;
  for (int a = 0; a < 3; ++a) {
    size[a] = m_grid.voxel[a] * float(m_grid.dims[a]);
    fsize[a] = fb.voxel[a] * float(fb.dims[a]);
    longest = std::max(longest, size[a]);
  }
  glUniform3f(gl::uniform(P, "vol_min"), m_grid.origin[0], m_grid.origin[1], m_grid.origin[2]);
  glUniform3f(gl::uniform(P, "vol_size"), size[0], size[1], size[2]);
  glUniform3f(gl::uniform(P, "field_min"), fb.origin[0], fb.origin[1], fb.origin[2]);
  glUniform3f(gl::uniform(P, "field_size"), fsize[0], fsize[1], fsize[2]);
  glUniform3f(gl::uniform(P, "texel"), 1.0f / float(fb.dims[0]), 1.0f / float(fb.dims[1]),
              1.0f / float(fb.dims[2]));
  const float step = longest / m_s.samples_per_unit;
  glUniform1f(gl::uniform(P, "step_len"), step);
  // Enough steps to cross the box diagonal twice (refracted rays turn back).
  const float diag = std::sqrt(size[0] * size[0] + size[1] * size[1] + size[2] * size[2]);
  glUniform1i(gl::uniform(P, "max_steps"), int(2.0f * diag / step) + 8);
  glUniform1f(gl::uniform(P, "iso"), m_s.iso);
  glUniform1f(gl::uniform(P, "tf_edge"), m_s.edge);
  glUniform3f(gl::uniform(P, "water_color"), m_s.water_color[0], m_s.water_color[1], m_s.water_color[2]);
  glUniform1f(gl::uniform(P, "absorption"), m_s.absorption);
  const V3 l = normalise({m_s.light_dir[0], m_s.light_dir[1], m_s.light_dir[2]});
  glUniform3f(gl::uniform(P, "light_dir"), l.x, l.y, l.z);
  glUniform1f(gl::uniform(P, "ior"), m_s.ior);
  glUniform1i(gl::uniform(P, "max_refractions"), m_s.refractions);
  glUniform1f(gl::uniform(P, "floor_z"), m_s.floor_z);
  glUniform2f(gl::uniform(P, "floor_min"), m_s.floor_min[0], m_s.floor_min[1]);
  glUniform2f(gl::uniform(P, "floor_max"), m_s.floor_max[0], m_s.floor_max[1]);
  glBindTextureUnit(5, m_field_skip[1]);
  glBindTextureUnit(6, m_occ_skip[1]);
  glUniform1i(gl::uniform(P, "field_skip"), 5);
  glUniform1i(gl::uniform(P, "occ_skip"), 6);
  glUniform1i(gl::uniform(P, "skip_empty"), m_s.skip_empty ? 1 : 0);
  const int* fs = m_field_skip_dims;
  const int* os = m_occ_skip_dims;
  glUniform3i(gl::uniform(P, "field_skip_dims"), fs[0], fs[1], fs[2]);
  glUniform3i(gl::uniform(P, "occ_skip_dims"), os[0], os[1], os[2]);
  float fcell[3], ocell[3];
  for (int a = 0; a < 3; ++a) {
    fcell[a] = fsize[a] / float(fb.dims[a]) * float(m_field_block);
    ocell[a] = size[a] / float(m_occ_dims[a]) * float(kOccSkipBlock);
  }
  glUniform3f(gl::uniform(P, "field_skip_cell"), fcell[0], fcell[1], fcell[2]);
  glUniform3f(gl::uniform(P, "occ_skip_cell"), ocell[0], ocell[1], ocell[2]);
  glUniform1i(gl::uniform(P, "count_samples"), m_count ? 1 : 0);
  if (m_count) {
    const GLuint zero = 0;
    glClearNamedBufferData(m_count_buf, GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
  }
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, m_count_buf);
  glBindVertexArray(m_vao_empty);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glQueryCounter(m_queries[3], GL_TIMESTAMP);
  // Upside down on the GPU (an exact copy), so that the read-back lands in the image's row order.
  glBlitNamedFramebuffer(m_fbo_color, m_fbo_flip, 0, 0, w, h, 0, h, w, 0, GL_COLOR_BUFFER_BIT,
                         GL_NEAREST);
  m_samples = RaySamples{};
  if (m_count) {
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    GLuint c[8];
    glGetNamedBufferSubData(m_count_buf, 0, sizeof(c), c);
    auto u64 = [&](int i) { return std::uint64_t(c[2 * i]) | (std::uint64_t(c[2 * i + 1]) << 32); };
    m_samples = {u64(0), u64(1), u64(2), u64(3)};
  }
  // The read-back timed on its own: the GPU is finished first (the read-back would wait for it).
  glFinish();
  const auto t_read = std::chrono::steady_clock::now();
  Image img;
  img.width = w;
  img.height = h;
  img.rgba.resize(std::size_t(w) * std::size_t(h) * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m_fbo_flip);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, img.rgba.data());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m_fbo_color);
  gl::check("Raycaster::render");
  if (depth && m_depth_output) {
    std::vector<float> d(std::size_t(w) * std::size_t(h));
    glNamedFramebufferReadBuffer(m_fbo_color, GL_COLOR_ATTACHMENT1);
    glReadPixels(0, 0, w, h, GL_RED, GL_FLOAT, d.data());
    glNamedFramebufferReadBuffer(m_fbo_color, GL_COLOR_ATTACHMENT0);
    gl::check("Raycaster::render (hit depth)");
    depth->resize(d.size());
    for (int y = 0; y < h; ++y)
      std::copy_n(d.data() + std::size_t(h - 1 - y) * std::size_t(w), std::size_t(w),
                  depth->data() + std::size_t(y) * std::size_t(w));
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  m_parts.readback_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_read).count();
  GLuint64 ns[4] = {0, 0, 0, 0};
  for (int q = 0; q < 4; ++q) glGetQueryObjectui64v(m_queries[q], GL_QUERY_RESULT, &ns[q]);
  auto ms = [&](int q) { return ns[q + 1] >= ns[q] ? double(ns[q + 1] - ns[q]) * 1e-6 : 0.0; };
  m_parts.skip_grids_ms = ms(0);
  m_parts.bounds_ms = ms(1);
  m_parts.rays_ms = ms(2);
  return img;
}

}  // namespace sph
