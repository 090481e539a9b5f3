// Wall collisions: nothing crosses a container wall or enters an obstacle, whatever its speed.
#include <gtest/gtest.h>

#include "collision.cuh"

using namespace sph;

namespace {
CollisionParams tank(bool open_top) {
  CollisionParams c{};
  c.count = 2;
  c.box[0] = CollisionBox{Vec3{0, 0, 0}, Vec3{1, 1, 1}, 1, open_top ? 1 : 0, 0};
  c.box[1] = CollisionBox{Vec3{0.4f, 0.4f, 0.0f}, Vec3{0.6f, 0.6f, 0.3f}, 0, 0, 0};
  return c;
}
}  // namespace

TEST(Collision, FastParticleStaysInsideTheContainer) {
  const auto c = tank(false);
  Vec3 x{0.9f, 0.5f, 0.8f}, v{50.0f, -3.0f, 40.0f};
  integrateParticle(c, 0.01f, Vec3{0, 0, -9.81f}, x, v);
  EXPECT_EQ(x.x, 1.0f);
  EXPECT_EQ(x.z, 1.0f);
  EXPECT_EQ(v.x, 0.0f) << "velocity into the wall removed";
  EXPECT_EQ(v.z, 0.0f);
  EXPECT_FLOAT_EQ(v.y, -3.0f) << "tangential velocity kept";
}

TEST(Collision, OpenTopLetsSplashesRise) {
  const auto c = tank(true);
  Vec3 x{0.5f, 0.9f, 0.99f}, v{0.0f, 0.0f, 5.0f};
  integrateParticle(c, 0.01f, Vec3{0, 0, 0}, x, v);
  EXPECT_FLOAT_EQ(x.z, 1.04f);
  EXPECT_EQ(v.z, 5.0f);
}

TEST(Collision, ObstaclePushesOutThroughNearestFace) {
  const auto c = tank(false);
  Vec3 x{0.41f, 0.5f, 0.1f}, v{1.0f, 0.0f, 0.0f};
  EXPECT_TRUE(collide(c, x, v));
  EXPECT_EQ(x.x, 0.4f);
  EXPECT_EQ(v.x, 0.0f);
  Vec3 y{0.5f, 0.5f, 0.29f}, w{0.0f, 0.0f, -2.0f};
  EXPECT_TRUE(collide(c, y, w));
  EXPECT_EQ(y.z, 0.3f);
  EXPECT_EQ(w.z, 0.0f);
  Vec3 z{0.2f, 0.2f, 0.2f}, u{1, 1, 1};
  EXPECT_FALSE(collide(c, z, u)) << "a particle in free fluid is untouched";
}

TEST(Collision, ReleasingOpenTopLetsFluidOverTheRim) {
  // domain.outflow = "remove" with an open top (CollisionBox::release): the side faces hold the
  // fluid that was inside, not what is above the rim or already outside the walls.
  auto c = tank(true);
  c.box[0].release = 1;
  Vec3 above{0.99f, 0.5f, 1.05f}, va{3.0f, 0.0f, 0.0f};
  integrateParticle(c, 0.01f, Vec3{0, 0, 0}, above, va);
  EXPECT_FLOAT_EQ(above.x, 1.02f) << "over the rim and out";
  EXPECT_EQ(va.x, 3.0f);
  Vec3 outside{1.1f, 0.5f, 0.5f}, vo{0.0f, 0.0f, -1.0f};
  integrateParticle(c, 0.01f, Vec3{0, 0, 0}, outside, vo);
  EXPECT_FLOAT_EQ(outside.x, 1.1f) << "fluid outside the walls is not pulled in";
  EXPECT_FLOAT_EQ(outside.z, 0.49f);
  Vec3 inside{0.99f, 0.5f, 0.5f}, vi{3.0f, 0.0f, 0.0f};
  integrateParticle(c, 0.01f, Vec3{0, 0, 0}, inside, vi);
  EXPECT_EQ(inside.x, 1.0f) << "fluid inside still stops at the side face";
  EXPECT_EQ(vi.x, 0.0f);
  // Without release the side faces reach up without end (the old behaviour, kept for scenes
  // without outflow).
  c.box[0].release = 0;
  Vec3 held{0.99f, 0.5f, 1.05f}, vh{3.0f, 0.0f, 0.0f};
  integrateParticle(c, 0.01f, Vec3{0, 0, 0}, held, vh);
  EXPECT_EQ(held.x, 1.0f);
}
