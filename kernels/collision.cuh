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
  // Container with an open top in a scene with domain.outflow = "remove": fluid may leave over
  // the rim. The faces hold only fluid that was inside (within the walls, not above the rim)
  // before the drift; fluid above the rim or outside the walls moves freely (the walls' particles
  // still repel it). Otherwise the side faces reach up without end and hold all fluid inside.
  int release;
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

// Whether x lies in a container: within its side faces and not above its rim.
SPH_HD bool inContainer(const CollisionBox& b, Vec3 x) {
  return x.x >= b.min.x && x.x <= b.max.x && x.y >= b.min.y && x.y <= b.max.y && x.z <= b.max.z;
}

// Returns true when the particle was moved. x_old: its position before the drift (for a
// releasing container, CollisionBox::release).
SPH_HD bool collide(const CollisionParams& C, Vec3 x_old, Vec3& x, Vec3& v) {
  const Vec3 x0 = x;
  for (int k = 0; k < C.count; ++k) {
    const CollisionBox& b = C.box[k];
    if (!b.keep_inside) collideOutside(b, x, v);
    else if (!b.release || inContainer(b, x_old)) collideInside(b, x, v);
  }
  return x.x != x0.x || x.y != x0.y || x.z != x0.z;
}
SPH_HD bool collide(const CollisionParams& C, Vec3& x, Vec3& v) { return collide(C, x, x, v); }

// Symplectic (semi-implicit) Euler for one fluid particle: kick with the new acceleration, drift
// with the new velocity, then resolve wall collisions.
SPH_HD void integrateParticle(const CollisionParams& C, float dt, Vec3 a, Vec3& x, Vec3& v) {
  v = v + dt * a;
  const Vec3 x_old = x;
  x = x + dt * v;
  collide(C, x_old, x, v);
}

}  // namespace sph
