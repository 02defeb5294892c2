// The host tracer, in every layout and build quality, against the brute-force double-precision oracle on the real meshes.
#include <doctest/doctest.h>

#include <memory>

#include "oracle.h"
#include "trace/host_tracer.h"

using namespace clrt;

namespace {

void check_mesh(const char* file, size_t ray_count) {
  const SceneDesc scene = load_scene(test::cached_mesh(file));
  std::unique_ptr<test::Oracle> oracle;
  std::vector<RtRay> rays;
  std::vector<test::OracleHit> expected;
  // every layout on the medium tree; on the fast one the default (wide) layout, on the high one
  // (spatial splits: references duplicated) the binary tree as built and its wide collapse
  for (BuildQuality quality : {BuildQuality::medium, BuildQuality::fast, BuildQuality::high}) {
  WorldOptions options;
  options.blas.quality = quality;
  World world(scene, options);
  REQUIRE(world.buffers().single);
  if (!oracle) {
    oracle = std::make_unique<test::Oracle>(world);
    rays = test::test_rays(world.scene().meshes[0], oracle->bounds(), ray_count, 1234);
    expected = test::oracle_hits(*oracle, rays);
  }
  const size_t refs = world.buffers().tris.size(), tris = world.scene().meshes[0].triangle_count();
  MESSAGE(std::string(file) << " (" << std::string(quality_name(quality)) << " build): " << refs << " references for " << tris << " triangles");
  if (quality == BuildQuality::high) CHECK_MESSAGE(refs > tris, "no reference split: the high build made no spatial split");
  CHECK(refs <= size_t(1.5 * double(tris)));
  std::vector<Layout> layouts{Layout::binary, Layout::wide, Layout::compressed};
  if (quality == BuildQuality::fast) layouts = {Layout::wide};
  if (quality == BuildQuality::high) layouts = {Layout::binary, Layout::wide};
  for (Layout layout : layouts) {
  for (Packets packets : {Packets::off, Packets::on}) {
  if (packets == Packets::on && layout != Layout::wide) continue;
  HostTracer tracer(Precision::single, 0, layout, packets);
  tracer.set_scene(world.buffers());
  std::vector<RtHit> hits;
  tracer.closest(rays, hits);
  test::Comparison c = test::compare_with_oracle(*oracle, rays, hits, expected);
  MESSAGE(std::string(file) << " (" << std::string(quality_name(quality)) << " build, " << std::string(layout_name(layout)) << " layout, packets " << packets_name(packets) << "): " << c.summary());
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
}

}  // namespace

TEST_CASE("host tracer vs oracle: bunny") { check_mesh("bunny.obj", 100000); }
TEST_CASE("host tracer vs oracle: armadillo") { check_mesh("armadillo.obj", 100000); }
TEST_CASE("host tracer vs oracle: dragon 48k") { check_mesh("dragon_48k.obj", 100000); }
TEST_CASE("host tracer vs oracle: dragon 871k") { check_mesh("dragon_871k.obj", 100000); }
