// Cost of one barrier of a 2-thread team (or OMP_NUM_THREADS), side by side, alternated:
// libgomp's `#pragma omp barrier` against dem::SpinBarrier (dem/barrier.hpp), the barrier of
// the DEM step loop. Prints the median over REPEATS blocks of ITERS barriers each.
//   dem_barrier_bench [ITERS=200000] [REPEATS=5]
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "dem/barrier.hpp"

int main(int argc, char** argv) {
  const int iters = argc > 1 ? std::atoi(argv[1]) : 200000;
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 5;
  const int team = std::max(2, omp_get_max_threads());
  std::vector<double> gomp, spin;
  millsim::dem::SpinBarrier bar;
  for (int r = 0; r < repeats; ++r) {
    double tg = 0, ts = 0;
#pragma omp parallel num_threads(team)
    {
      int sense = bar.sense();
#pragma omp barrier
      double c0 = omp_get_wtime();
      for (int i = 0; i < iters; ++i) {
#pragma omp barrier
      }
      double c1 = omp_get_wtime();
#pragma omp single
      tg = c1 - c0;
      c0 = omp_get_wtime();
      for (int i = 0; i < iters; ++i) bar.wait(team, sense);
      c1 = omp_get_wtime();
#pragma omp single
      ts = c1 - c0;
    }
    gomp.push_back(tg / iters * 1e9);
    spin.push_back(ts / iters * 1e9);
    std::printf("block %d: omp barrier %.0f ns, SpinBarrier %.0f ns\n", r, gomp.back(), spin.back());
  }
  std::sort(gomp.begin(), gomp.end());
  std::sort(spin.begin(), spin.end());
  std::printf("team of %d, median of %d blocks of %d: omp barrier %.0f ns, SpinBarrier %.0f ns (ratio %.2f)\n", team,
              repeats, iters, gomp[repeats / 2], spin[repeats / 2], gomp[repeats / 2] / spin[repeats / 2]);
}
