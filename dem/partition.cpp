// The thread partitions: which rows of the list (pair loop) and which particles (walls,
// integration) each thread owns, split at multiples of kBlock by the estimated work
// (split_by_cost over the costs the rebuild set; with Balance::Measured weighted by each
// thread's measured speed, update_shares; or fixed shares), or in equal counts for a list
// this team did not build (equal_partition); and what follows from a partition: the force
// buffers, each thread's foreign list (the particles its rows write that another thread
// owns) and the shared particles (written by the rows of two or more threads). Enters: the
// list, the costs (pcost_, row_cost_), the phase times; leaves: row_split_, part_split_,
// given_*, share_*, foreign_, fsplit_, fseen_, shared_, the buffers' sizes. Not hot: once per
// rebuild (called by the team's rebuild, dem/step/neighbour_list.hpp), O(particles).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <vector>

#include "dem/simulation.hpp"

namespace millsim::dem {

// The other threads' force buffers zeroed for the team, and their entries and the shared
// particles listed for the current partition (a list not built by this team: import_state,
// set_threads; a rebuild lists them itself).
void Simulation::reset_partition_buffers() {
  const std::size_t N = pos_.size();
  for (int q = 0; q < nthreads_ && nthreads_ > 1; ++q) {
    fbuf_[q].assign(N, Vec3{});
    tbuf_[q].assign(N, Vec3{});
    rbuf_[q].assign(N, 0.0);
  }
  build_foreign();
}

// Rows and particles in equal counts, each part starting at a multiple of kBlock (the energy
// blocks are then summed by one thread each): the partition of a list that was not built by
// this team (import_state, set_threads, the guard's list). The next rebuild balances it.
void Simulation::equal_partition() {
  const int T = nthreads_;
  const std::size_t N = pos_.size();
  row_split_.assign(T + 1, static_cast<int>(N));
  row_split_[0] = 0;
  for (int q = 1; q < T; ++q) {
    const std::size_t b = (N * q / T + kBlock / 2) / kBlock * kBlock;
    row_split_[q] = std::clamp(static_cast<int>(std::min(b, N)), row_split_[q - 1], static_cast<int>(N));
  }
  part_split_ = row_split_;
}
// 6. Thread partitions, balanced by an estimate of the work. Particles (walls, integration)
// by count and touching wall contacts; rows (pair loop) by list entries, touching contacts,
// and entries whose neighbour j another thread owns (it moved j in this step's part A, so
// reading j's cache lines is a transfer between the cores: with the half list these sit
// at the upper edge of each thread's rows; the weight: dem/step/neighbour_list.hpp). The particle
// split is made first; a row's owner for the remote test is the owner of its particle.
// Deterministic: it depends on the state only, not on timings. In three parts for the team
// (rebuild_team): the particle split (one thread, after the permute), the row costs (every
// thread, its range, in the matching pass; the weights k*Cost: dem/step/neighbour_list.hpp), the
// row split and buffers (one thread).
namespace {
// out[t] = first index of part t (t = 1 .. T-1) for the prefix sums of cost(i), i < N: equal
// parts, or (share, Balance::Measured) part t a share[t] of the total; with align > 1 each
// first index moved to the nearest multiple of align. given[t]: the cost of part t.
template <class Cost>
void split_by_cost(std::vector<int>& out, int T, std::size_t N, Cost cost, const std::vector<double>* share,
                   std::vector<double>& given, int align = 1) {
  double total = 0;
  for (std::size_t i = 0; i < N; ++i) total += cost(i);
  double done = 0, at = 0;
  int tt = 1;
  given.assign(T, 0.0);
  auto bound = [&](int q) {
    if (!share) return total * q / T;
    double f = 0;
    for (int u = 0; u < q; ++u) f += (*share)[u];
    return total * f;
  };
  double next = bound(1);
  for (std::size_t i = 0; i < N && tt < T; ++i) {
    done += cost(i);
    while (tt < T && done >= next) {
      out[tt] = static_cast<int>(i + 1);
      given[tt - 1] = done - at;
      at = done;
      next = bound(++tt);
    }
  }
  given[tt - 1] = total - at;  // the last part that is not empty
  if (align > 1) {
    for (int t = 1; t < T; ++t)
      out[t] = std::clamp((out[t] + align / 2) / align * align, out[t - 1], static_cast<int>(N));
    for (int t = 0; t < T; ++t) {  // recounted for the moved bounds
      double w = 0;
      for (int i = out[t]; i < out[t + 1]; ++i) w += cost(static_cast<std::size_t>(i));
      given[t] = w;
    }
  }
}
}  // namespace

void Simulation::set_fixed_shares(const std::vector<double>& shares) {
  double sum = 0;
  for (const double x : shares) sum += x;
  if (shares.size() != static_cast<std::size_t>(nthreads_) || !(std::fabs(sum - 1.0) < 1e-9) ||
      std::any_of(shares.begin(), shares.end(), [](double x) { return !(x > 0); }))
    throw std::invalid_argument("Simulation::set_fixed_shares: one positive share per thread, summing to 1");
  share_p_ = share_r_ = shares;
  fixed_shares_ = true;
  list_valid_ = false;  // the next step rebuilds with them
}

void Simulation::update_shares() {
  // Balance::Measured: thread t ran its given particle work (walls, integration, its foreign
  // entries) and row work (pair loop) in the times measured since the last partition; its
  // speed is work / time, and the next partition gives it a share of the work proportional to
  // its speed, averaged with the previous share (a rebuild interval's timing is noisy) and
  // kept within [0.25, 1.75] / T (a thread that was descheduled once does not lose its work).
  const int T = nthreads_;
  if (share_p_.size() != static_cast<std::size_t>(T)) {
    share_p_.assign(T, 1.0 / T);
    share_r_.assign(T, 1.0 / T);
    given_p_.clear();
    given_r_.clear();
  }
  const std::size_t TT = static_cast<std::size_t>(T);
  std::vector<double> bp(T, 0.0), br(T, 0.0);  // busy times so far
  for (int t = 0; t < T && phase_.size() == TT; ++t) {
    bp[t] = phase_[t].walls + phase_[t].integrate + phase_[t].reduce;
    br[t] = phase_[t].pairs;
  }
  const bool have = given_p_.size() == TT && given_r_.size() == TT && busy_p_at_.size() == TT && busy_r_at_.size() == TT;
  if (have) {
    std::vector<double> vp(T), vr(T);
    bool ok = true;
    double sp = 0, sr = 0;
    for (int t = 0; t < T; ++t) {
      const double tp = bp[t] - busy_p_at_[t], tr = br[t] - busy_r_at_[t];
      ok &= tp > 1e-5 && tr > 1e-5 && given_p_[t] > 0 && given_r_[t] > 0;
      if (!ok) break;
      vp[t] = given_p_[t] / tp;
      vr[t] = given_r_[t] / tr;
      sp += vp[t];
      sr += vr[t];
    }
    if (ok) {
      auto blend = [&](std::vector<double>& share, const std::vector<double>& v, double sum) {
        double tot = 0;
        for (int t = 0; t < T; ++t) {
          share[t] = std::clamp(0.5 * share[t] + 0.5 * v[t] / sum, 0.25 / T, 1.75 / T);
          tot += share[t];
        }
        for (int t = 0; t < T; ++t) share[t] /= tot;
      };
      blend(share_p_, vp, sp);
      blend(share_r_, vr, sr);
    }
  }
  busy_p_at_ = bp;
  busy_r_at_ = br;
}

void Simulation::partition_particles() {
  const std::size_t N = pos_.size();
  row_split_.assign(nthreads_ + 1, static_cast<int>(N));
  part_split_.assign(nthreads_ + 1, static_cast<int>(N));
  row_split_[0] = part_split_[0] = 0;
  if (nthreads_ > 1) {
    const bool shared = fixed_shares_ || scene_.balance == Balance::Measured;
    if (!fixed_shares_ && shared) update_shares();
    // The costs were set in the permute (by every thread, its slots; a popcount there once,
    // not three times here in one thread: without -mpopcnt it is a library call).
    auto cost = [&](std::size_t i) { return pcost_[i]; };
    // Each part starts at a multiple of 8 particles, so its range of every particle array
    // starts on a cache line (8 Vec3 = 3 lines; the arrays are aligned): the vectorised loops
    // over it (part D, wall candidates) then load and store whole lines (from the middle of a
    // line, most 64-byte accesses straddle two).
    split_by_cost(part_split_, nthreads_, N, cost, shared ? &share_p_ : nullptr, given_p_, kBlock);
    row_cost_.resize(N);
  }
}

void Simulation::partition_rows() {
  const std::size_t N = pos_.size();
  if (nthreads_ > 1)
    split_by_cost(row_split_, nthreads_, N, [&](std::size_t i) { return row_cost_[i]; },
                  fixed_shares_ || scene_.balance == Balance::Measured ? &share_r_ : nullptr, given_r_, kBlock);
  for (int q = 0; q < nthreads_ && nthreads_ > 1; ++q) {
    fbuf_[q].resize(N);
    tbuf_[q].resize(N);
    rbuf_[q].resize(N);
  }
  foreign_.resize(nthreads_);
  fsplit_.resize(nthreads_);
  fseen_.resize(nthreads_);
  shared_.resize(N);
}

void Simulation::build_foreign() {
  const int T = nthreads_;
  foreign_.resize(T);
  fsplit_.resize(T);
  fseen_.resize(T);
  shared_.assign(pos_.size(), 0);
  bool valid = true;
  for (int t = 0; t < T; ++t) valid &= build_foreign_of(t);
  if (T > 1 && valid) {
    foreign_mark_shared(0, pos_.size());
    for (int t = 0; t < T; ++t) foreign_split(t);
  }
}

bool Simulation::build_foreign_of(int t) {
  const int T = nthreads_;
  const std::size_t N = pos_.size();
  if (T < 2 || row_split_.size() != static_cast<std::size_t>(T) + 1 ||
      part_split_.size() != static_cast<std::size_t>(T) + 1 || row_.size() != N + 1 ||
      static_cast<std::size_t>(row_split_[T]) != N) {  // no valid list: the next step rebuilds
    foreign_[t].clear();
    fsplit_[t].assign(T + 1, 0);
    return false;
  }
  foreign_begin(t);
  for (int i = row_split_[t]; i < row_split_[t + 1]; ++i) {
    foreign_add(t, i);
    for (int k = row_[i]; k < row_[i + 1]; ++k) foreign_add(t, nbr_[k]);
  }
  foreign_end(t);
  return true;
}
void Simulation::foreign_split(int t) {
  auto& out = foreign_[t];
  out.erase(std::remove_if(out.begin(), out.end(), [&](std::int32_t j) { return shared_[j] != 0; }), out.end());
  auto& fs = fsplit_[t];
  fs.assign(nthreads_ + 1, 0);
  for (int u = 0; u <= nthreads_; ++u)
    fs[u] = static_cast<int>(std::lower_bound(out.begin(), out.end(), part_split_[u]) - out.begin());
}

void Simulation::foreign_begin(int t) {
  foreign_[t].clear();
  fseen_[t].assign(pos_.size(), 0);
}

void Simulation::foreign_end(int t) { std::sort(foreign_[t].begin(), foreign_[t].end()); }

}  // namespace millsim::dem
