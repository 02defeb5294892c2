// The host tracer, in every layout and build quality, against the brute-force double-precision oracle on the real meshes.
#include <doctest/doctest.h>

#include "oracle.h"
#include "trace/host_tracer.h"

using namespace clrt;

namespace {

void check_mesh(const char* file, size_t ray_count) {
  const Scene scene = load_scene(test::cached_mesh(file));
  for (BuildQuality quality : {BuildQuality::fast, BuildQuality::medium, BuildQuality::high}) {
  WorldOptions options;
  options.blas.quality = quality;
  World world(scene, options);
  REQUIRE(world.buffers().single);
  test::Oracle oracle(world);
  std::vector<RtRay> rays = test::test_rays(world.scene().meshes[0], oracle.bounds(), ray_count, 1234);
  // the layouts on every build quality; the spatial splits of high duplicate references
  const size_t refs = world.buffers().tris.size(), tris = world.scene().meshes[0].triangle_count();
  MESSAGE(std::string(file) << " (" << std::string(quality_name(quality)) << " build): " << refs << " references for " << tris << " triangles");
  if (quality == BuildQuality::high) CHECK_MESSAGE(refs > tris, "no reference split: the high build made no spatial split");
  CHECK(refs <= size_t(1.5 * double(tris)));
  for (Layout layout : {Layout::binary, Layout::wide, Layout::compressed}) {
  if (quality != BuildQuality::medium && layout == Layout::compressed) continue;
  HostTracer tracer(Precision::single, 0, layout);
  tracer.set_scene(world.buffers());
  std::vector<RtHit> hits;
  tracer.closest(rays, hits);
  test::Comparison c = test::compare_with_oracle(oracle, rays, hits);
  MESSAGE(std::string(file) << " (" << std::string(quality_name(quality)) << " build, " << std::string(layout_name(layout)) << " layout): " << c.summary());
  CHECK_MESSAGE(c.ok(), c.summary());
  // Any-hit agrees with closest-hit on every ray.
  std::vector<uint8_t> occ;
  tracer.occluded(rays, occ);
  size_t disagree = 0;
  for (size_t i = 0; i < rays.size(); ++i) disagree += (occ[i] != 0) != (hits[i].instance_id != RT_INVALID);
  CHECK_MESSAGE(disagree == 0, disagree << " rays where any-hit and closest-hit disagree");
  }
  }
}

}  // namespace

TEST_CASE("host tracer vs oracle: bunny") { check_mesh("bunny.obj", 100000); }
TEST_CASE("host tracer vs oracle: armadillo") { check_mesh("armadillo.obj", 100000); }
TEST_CASE("host tracer vs oracle: dragon 48k") { check_mesh("dragon_48k.obj", 100000); }
TEST_CASE("host tracer vs oracle: dragon 871k") { check_mesh("dragon_871k.obj", 100000); }
