// Collision handling with the scene's box walls (the paper's "collisions" in the force pass,
// section 3). Boundary particles repel fluid through pressure, but an isolated splash particle
// has too little density to build pressure and could cross a wall; after each drift a fluid
// particle found beyond a wall face is put back on the face and loses its velocity into the wall.
#pragma once

#include "common.cuh"

namespace sph {

constexpr int kMaxCollisionBoxes = 16;

struct CollisionBox {
  Vec3 min, max;
  int keep_inside;  // 1: container (fluid stays inside), 0: obstacle (fluid stays outside)
  int open_top;     // container only: no lid at max.z
};

struct CollisionParams {
  int count;
  CollisionBox box[kMaxCollisionBoxes];
};

// Clamps x into the container and zeroes the velocity component that points out of it.
SPH_HD void collideInside(const CollisionBox& b, Vec3& x, Vec3& v) {
  if (x.x < b.min.x) { x.x = b.min.x; if (v.x < 0.0f) v.x = 0.0f; }
  if (x.x > b.max.x) { x.x = b.max.x; if (v.x > 0.0f) v.x = 0.0f; }
  if (x.y < b.min.y) { x.y = b.min.y; if (v.y < 0.0f) v.y = 0.0f; }
  if (x.y > b.max.y) { x.y = b.max.y; if (v.y > 0.0f) v.y = 0.0f; }
  if (x.z < b.min.z) { x.z = b.min.z; if (v.z < 0.0f) v.z = 0.0f; }
  if (!b.open_top && x.z > b.max.z) { x.z = b.max.z; if (v.z > 0.0f) v.z = 0.0f; }
}

// Pushes a particle that entered an obstacle out through the nearest face.
SPH_HD void collideOutside(const CollisionBox& b, Vec3& x, Vec3& v) {
  if (x.x <= b.min.x || x.x >= b.max.x || x.y <= b.min.y || x.y >= b.max.y || x.z <= b.min.z ||
      x.z >= b.max.z)
    return;
  const float d[6] = {x.x - b.min.x, b.max.x - x.x, x.y - b.min.y,
                      b.max.y - x.y, x.z - b.min.z, b.max.z - x.z};
  int f = 0;
  for (int k = 1; k < 6; ++k)
    if (d[k] < d[f]) f = k;
  switch (f) {
    case 0: x.x = b.min.x; if (v.x > 0.0f) v.x = 0.0f; break;
    case 1: x.x = b.max.x; if (v.x < 0.0f) v.x = 0.0f; break;
    case 2: x.y = b.min.y; if (v.y > 0.0f) v.y = 0.0f; break;
    case 3: x.y = b.max.y; if (v.y < 0.0f) v.y = 0.0f; break;
    case 4: x.z = b.min.z; if (v.z > 0.0f) v.z = 0.0f; break;
    default: x.z = b.max.z; if (v.z < 0.0f) v.z = 0.0f; break;
  }
}

// Returns true when the particle was moved.
SPH_HD bool collide(const CollisionParams& C, Vec3& x, Vec3& v) {
  const Vec3 x0 = x;
  for (int k = 0; k < C.count; ++k) {
    if (C.box[k].keep_inside) collideInside(C.box[k], x, v);
    else collideOutside(C.box[k], x, v);
  }
  return x.x != x0.x || x.y != x0.y || x.z != x0.z;
}

// Symplectic (semi-implicit) Euler for one fluid particle: kick with the new acceleration, drift
// with the new velocity, then resolve wall collisions.
SPH_HD void integrateParticle(const CollisionParams& C, float dt, Vec3 a, Vec3& x, Vec3& v) {
  v = v + dt * a;
  x = x + dt * v;
  collide(C, x, v);
}

}  // namespace sph
