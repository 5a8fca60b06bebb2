// Load-to-use latency of this machine's memory hierarchy by working-set size: a dependent
// chain of loads through a random cyclic permutation of 64-byte lines (each load's address
// comes from the previous load, so nothing overlaps and no prefetcher can guess the next
// line). Where the latency steps up, a cache level ends: on this project's VM about 1 MiB
// (L2) and 4-8 MiB (the L3 share of the VM), the sizes the DEM beds are compared against in
// docs/performance-history.md (a bed's per-step working set: particle arrays, list, contact history).
//   dem_memory_latency [MAX_MIB]       (default 256; sizes 64 KiB .. MAX_MIB, doubling)
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <random>
#include <vector>

volatile std::size_t sink;

int main(int argc, char** argv) {
  const double max_mib = argc > 1 ? std::atof(argv[1]) : 256.0;
  if (!(max_mib >= 0.0625)) {
    std::fprintf(stderr, "dem_memory_latency: MAX_MIB must be at least 0.0625, got %s\n", argv[1]);
    return 1;
  }
  std::printf("working set   latency per dependent load\n");
  for (std::size_t kib = 64; kib <= static_cast<std::size_t>(max_mib * 1024); kib *= 2) {
    const std::size_t lines = kib * 1024 / 64;
    std::vector<std::size_t> perm(lines);
    std::iota(perm.begin(), perm.end(), std::size_t{0});
    std::shuffle(perm.begin(), perm.end(), std::mt19937_64(1));
    // One index per line (8 words a line): line perm[k] points to line perm[k + 1].
    std::vector<std::size_t> next(lines * 8, 0);
    for (std::size_t k = 0; k < lines; ++k) next[perm[k] * 8] = perm[(k + 1) % lines] * 8;
    std::size_t p = 0;
    for (std::size_t k = 0; k < lines; ++k) p = next[p];  // warm: every line once
    const std::size_t loads = 20000000;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t k = 0; k < loads; ++k) p = next[p];
    const double ns = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() * 1e9 / loads;
    sink = p;  // the chain's result is used: the loads are kept
    std::printf("%8.2f MiB   %6.1f ns\n", kib / 1024.0, ns);
  }
  return 0;
}
