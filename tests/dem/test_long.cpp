// Long runs (CTest label "long"): the Kotake 30-3 mill of science.md §5 through the whole
// procedure with a short sampled time: containment, ledger closure, steady state reached.
#include <gtest/gtest.h>

#include "dem/run.hpp"
#include "tests/dem/dem_test_util.hpp"

using namespace millsim::dem;

TEST(KotakeLong, Mill30_3ShortSample) {
  Scene s = test::kotake_scene(0.030, 17, 0.003, 3290);
  s.procedure.settle_max_time = 1.0;
  s.procedure.settle_speed = 0.01;
  s.procedure.steady_window = 0.5;
  s.procedure.steady_tolerance = 0.1;
  s.procedure.spinup_max_time = 3.0;
  s.procedure.sample_time = 0.2;
  s.procedure.windows = 2;
  const RunResult r = run_mill(s, {}, 1);
  EXPECT_EQ(r.n_particles, 3307);
  EXPECT_TRUE(r.settled);
  EXPECT_EQ(r.max_excursion, 0.0);
  EXPECT_LT(r.ledger.relative_residual(), 0.01);
  EXPECT_GT(r.power, 0.0);
  EXPECT_NEAR(r.power, r.torque * s.mill.speed, 0.01 * r.power);
}
