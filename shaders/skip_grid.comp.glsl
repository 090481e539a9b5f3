#version 450 core
// Skip grids for raycast.frag.glsl's empty-space skipping, one per source texture (the distance
// field, the occupancy grid). A skip cell covers `block` source voxels along each axis; it is
// free when every voxel that a sample anywhere in it can read is above thr: the trilinear
// fetch of the field reads the voxels either side of a point and the nearest fetch of the
// occupancy one, so a cell's own voxels and one more all round (clamped at the texture's edge,
// as the fetches are), which also covers a point's last-bit rounding across the cell's face.
// Then, per cell, the Chebyshev distance in cells to the nearest cell that is not free, capped
// at kMaxReach (0: the cell itself is not free; k: every cell within k - 1 is free), in three
// passes, one per axis: d(m) = min over m' on the axis's line of max(|m - m'|, d_prev(m')),
// which composes the distance one axis at a time. Cells beyond the grid count as free: a
// point outside it reads the clamped edge voxels, which lie in the grid's edge cells.
layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

uniform int pass;       // 0: free flags from src; 1: the distance along `axis` from grid_in
uniform sampler3D src;  // pass 0: the field (R32F, m) or the occupancy (R8: 0, or 1/255 occupied)
uniform ivec3 src_dims;
uniform int block;      // source voxels per skip cell along each axis
uniform float thr;      // free: every voxel read is > thr
uniform ivec3 dims;     // skip cells
uniform ivec3 axis;     // pass 1: (1,0,0), (0,1,0) or (0,0,1)
layout(r8ui, binding = 0) uniform readonly uimage3D grid_in;
layout(r8ui, binding = 1) uniform writeonly uimage3D grid_out;

const int kMaxReach = 15;

void main() {
  const ivec3 m = ivec3(gl_GlobalInvocationID);
  if (any(greaterThanEqual(m, dims))) return;
  int v = 0;
  if (pass == 0) {
    const ivec3 lo = max(m * block - 1, ivec3(0));
    const ivec3 hi = min(m * block + block, src_dims - 1);
    bool free_cell = true;
    for (int z = lo.z; z <= hi.z && free_cell; ++z)
      for (int y = lo.y; y <= hi.y && free_cell; ++y)
        for (int x = lo.x; x <= hi.x && free_cell; ++x)
          free_cell = texelFetch(src, ivec3(x, y, z), 0).r > thr;
    v = free_cell ? kMaxReach : 0;
  } else {
    v = int(imageLoad(grid_in, m).r);
    // Past k >= v no cell can lower it: max(k, .) >= v.
    for (int k = 1; k < v; ++k) {
      const ivec3 a = m - k * axis, b = m + k * axis;
      if (all(greaterThanEqual(a, ivec3(0)))) v = min(v, max(k, int(imageLoad(grid_in, a).r)));
      if (all(lessThan(b, dims))) v = min(v, max(k, int(imageLoad(grid_in, b).r)));
    }
  }
  imageStore(grid_out, m, uvec4(uint(v)));
}
