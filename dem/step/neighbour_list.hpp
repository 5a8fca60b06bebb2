#pragma once
// Part of the step path's translation unit (dem/step/step_loop.cpp): the neighbour list. The
// cell grid over the bed, the particles re-sorted by cell, the half Verlet list (CSR: row_,
// nbr_) with the contacts in progress carried to their new entries (hidx_, the history pools
// refilled in list order), and the end of a contact whose pair left the list
// (end_unmatched). Built by the whole team inside the step region (rebuild_team, stages 1-7
// below, with the thread partitions of dem/partition.cpp), or at a region's start by a team of
// its own (rebuild()). Enters: positions, species, wall records, the old list and its pools;
// leaves: the particle arrays and wall records in the new order, the list, hidx_, the pools,
// the partitions and foreign lists, the reference positions of the displacement test, the
// events of the unmatched contacts. Hot: a rebuild runs when a particle has moved half the
// skin (the phase time "rebuild"); its loops are build_rows (branch-free distance tests over
// runs of cells), rebuild_permute and the matching pass of rebuild_team.
#ifndef MILLSIM_DEM_STEP_TU
#error "a part of the step path's translation unit: included by dem/step/step_loop.cpp only"
#endif
#include <omp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "dem/simulation.hpp"
#include "dem/step/shared.hpp"

namespace millsim::dem {

// 1. The rebuild's first pass, thread tid of T: the contacts in progress of its rows (its
// pool, in list order; the whole list by thread 0 when the thread count changed since the
// list was built), its pool emptied; the bounding box, finiteness and species of the slots
// [N tid / T, N (tid + 1) / T).
void Simulation::rebuild_scan(int tid) {
  const int T = nthreads_;
  const std::size_t N = pos_.size();
  const bool logging = logs_contacts();
  RbPart& R = rbp_[tid];
  R.carried.clear();
  const bool per_thread = row_split_.size() == static_cast<std::size_t>(T) + 1 &&
                          pool_.size() == static_cast<std::size_t>(T);
  // The records point into the pools, which are then swapped with old_pool_ (their buffers
  // stay where they are): the history is copied once, in the refill (7.), from where it lies.
  // (for_each_touching is the const walker; the pools are this object's, end_unmatched may
  // update a record's history and log, hence the casts.)
  auto keep = [&](std::size_t i, int k, const ContactHist& h, const LogHist* l) {
    R.carried.push_back({id_[i], id_[nbr_[k]], const_cast<ContactHist*>(&h),
                         logging ? const_cast<LogHist*>(l) : nullptr});
  };
  if (per_thread) {
    for_each_touching(keep, static_cast<std::size_t>(tid), static_cast<std::size_t>(tid) + 1);
    std::swap(pool_[tid], old_pool_[tid]);
    pool_[tid].clear();
  } else if (tid == 0) {
    for_each_touching(keep);
    if (old_pool_.size() < pool_.size()) old_pool_.resize(pool_.size());
    for (std::size_t q = 0; q < pool_.size(); ++q) {
      std::swap(pool_[q], old_pool_[q]);
      pool_[q].clear();  // resized after the pass (rebuild_team)
    }
  }
  const std::size_t s0 = N * tid / T, s1 = N * (tid + 1) / T;
  R.present.assign(ns_, 0);
  R.any = s1 > s0;
  R.finite = true;
  if (!R.any) return;
  Vec3 lo = pos_[s0], hi = pos_[s0];
  bool finite = true;  // std::min/max skip NaN: test the positions themselves
  for (std::size_t i = s0; i < s1; ++i) {
    lo.x = std::min(lo.x, pos_[i].x); lo.y = std::min(lo.y, pos_[i].y); lo.z = std::min(lo.z, pos_[i].z);
    hi.x = std::max(hi.x, pos_[i].x); hi.y = std::max(hi.y, pos_[i].y); hi.z = std::max(hi.z, pos_[i].z);
    finite &= std::isfinite(pos_[i].x + pos_[i].y + pos_[i].z);
    R.present[spc_[i]] = 1;
  }
  R.lo = lo;
  R.hi = hi;
  R.finite = finite;
}

// 2. The cell grid over the particles' bounding box, cell size from the small particles, from
// the threads' first passes (every thread computes the same). Radii are the species' (the
// smallest, and the largest of those at most twice the smallest: the "small" particles).
// False when the positions are not finite or run away (issue 6, dem/state.hpp: the grid
// would be invalid).
bool Simulation::rebuild_grid(Grid& g, Vec3& lo) const {
  Vec3 hi{};
  bool first = true, finite = true;
  std::vector<std::uint8_t> present(ns_, 0);
  for (const RbPart& R : rbp_) {
    finite &= R.finite;
    if (!R.any) continue;
    for (int s = 0; s < ns_; ++s) present[s] |= R.present[s];
    if (first) {
      lo = R.lo;
      hi = R.hi;
      first = false;
      continue;
    }
    lo.x = std::min(lo.x, R.lo.x); lo.y = std::min(lo.y, R.lo.y); lo.z = std::min(lo.z, R.lo.z);
    hi.x = std::max(hi.x, R.hi.x); hi.y = std::max(hi.y, R.hi.y); hi.z = std::max(hi.z, R.hi.z);
  }
  double rmin = std::numeric_limits<double>::infinity();
  for (int s = 0; s < ns_; ++s)
    if (present[s]) rmin = std::min(rmin, scene_.species[s].radius);
  const double rsplit = 2.0 * rmin * (1 + 1e-9);
  double rsmall = 0;
  for (int s = 0; s < ns_; ++s)
    if (present[s] && scene_.species[s].radius <= rsplit) rsmall = std::max(rsmall, scene_.species[s].radius);
  double h = 2.0 * rsmall + skin_;
  const double lim = 1e8 * h;
  if (!finite || !(hi.x - lo.x < lim && hi.y - lo.y < lim && hi.z - lo.z < lim)) return false;
  const std::size_t N = pos_.size();
  // The axes by extent, shortest first (ties in x, y, z order): the cell order runs fastest
  // along the shortest and slowest along the longest. The particles are sorted by cell and the
  // threads' parts are ranges of that order, so the parts meet across a plane normal to the
  // longest extent — the smallest cross-section of a box-like bed (in a drum: across the
  // diameter, not the axis; on 30-3 the reduction of the entries written across the threads
  // took a quarter of the time) — and the slabs of one slow-axis cell are the thinnest
  // (neighbours closest in index). Chosen at every rebuild from the current extents: a
  // function of the state alone (the same run on any thread count, restarts included).
  const double ext[3] = {hi.x - lo.x, hi.y - lo.y, hi.z - lo.z};
  int ax[3] = {0, 1, 2};
  std::stable_sort(ax, ax + 3, [&](int a, int b) { return ext[a] < ext[b]; });
  int nx, ny, nz;
  for (;;) {
    nx = static_cast<int>(ext[ax[0]] / h) + 1;
    ny = static_cast<int>(ext[ax[1]] / h) + 1;
    nz = static_cast<int>(ext[ax[2]] / h) + 1;
    if (static_cast<double>(nx) * ny * nz <= std::max<double>(4096.0, 8.0 * N)) break;
    h *= 1.25;
  }
  g = Grid{h, rsplit, rsmall, nx, ny, nz, {ax[0], ax[1], ax[2]}};
  return true;
}

// The guard's list (runaway or non-finite positions): the current list kept if its shape fits,
// else an empty one; the guard of the step chunk (find_fault, called by run_mill) stops the
// run at the chunk's end. One thread.
void Simulation::rebuild_runaway() {
  const std::size_t N = pos_.size();
  runaway_ = true;
  if (row_.size() != N + 1 || row_split_.size() != static_cast<std::size_t>(nthreads_) + 1) {
    row_.assign(N + 1, 0);
    nbr_.clear();
    hidx_.clear();
    equal_partition();
    build_foreign();
  }
  xref_ = pos_;
  list_valid_ = true;
}

namespace {
// The work estimate of the partitions (6, dem/partition.cpp): per list entry, touching contact, row,
// entry whose j another thread owns, particle, touching wall contact. kRemoteCost was 30,
// set when the threads met across the drum's axis; since they meet across its diameter
// (f0fb7ef) and the writer zeroes its buffer slots (fb214b2) an entry across the threads
// costs less: alternated block by block in one process (so the threads keep their vCPUs),
// 2 threads, 10,000 steps, 4 rounds, 30-3 gave 62.4 / 81.7 / 82.8 / 83.5 M for 30 / 15 / 8 /
// 4 from the benchmark's steady state and 105.6 / 110.3 / 111.0 / 109.7 M from another; 5-3
// (3000 steps, 3 rounds) 35.6 / 34.9 / 34.4 / 33.9 M and 30.9 / 31.1 / 30.4 / 29.5 M. 15 keeps
// 30-3's gain and costs 5-3 at most 2 % (docs/performance-history.md).
constexpr double kEntryCost = 1, kContactCost = 20, kRowCost = 4, kRemoteCost = 15, kParticleCost = 4,
                 kWallCost = 20;
}  // namespace

// 3. Re-sort particles by cell (stable: deterministic): the order from the cells of every
// particle (cell_of_, by the team); the offsets of the threads' contacts in progress in
// carried_ (each thread points to its own in the permute stage), the buffers of the permute
// and the large particles. One thread.
void Simulation::rebuild_order(const Grid& g) {
  const std::size_t N = pos_.size();
  const bool logging = logs_contacts();
  const int ncell = g.nx * g.ny * g.nz;
  cell_start_.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < N; ++i) ++cell_start_[cell_of_[i] + 1];
  for (int c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  order_.resize(N);
  {
    std::vector<std::int32_t>& fill = carried_start_;  // scratch
    fill.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < N; ++i) order_[fill[cell_of_[i]]++] = static_cast<std::int32_t>(i);
  }
  std::size_t nc = 0;
  for (RbPart& R : rbp_) {
    R.offset = nc;
    nc += R.carried.size();
  }
  carried_.resize(nc);  // pointers to the threads' records (each thread fills its own)
  for (auto* v : {&pos_s_, &vel_s_, &omg_s_, &frc_s_, &trq_s_}) v->resize(N);
  for (auto* v : {&spc_s_, &id_s_, &cell_s_}) v->resize(N);
  if (nslots_ > 0) {
    scratch_h_.resize(N * static_cast<std::size_t>(nslots_));
    scratch_l_.resize(logging ? N * static_cast<std::size_t>(nslots_) : 0);
    scratch_m_.resize(N);
  }
  row_.resize(N + 1);
  if (nthreads_ > 1) pcost_.resize(N);
  if (tnbr_.size() != static_cast<std::size_t>(nthreads_)) tnbr_.resize(nthreads_);
  tbase_.resize(nthreads_);
  // The grid and the large particles (indices in the new order), for the list build of every
  // thread.
  grid_ = g;
  large_.clear();
  for (std::size_t k = 0; k < N; ++k)
    if (rad_[order_[k]] > g.rsplit) large_.push_back(static_cast<std::int32_t>(k));
}

void Simulation::rebuild_permute(int k0, int k1) {
  // 3 (cont.). New slots [k0, k1) of every particle array from their old slots order_[k]
  // into the second buffers (swapped in afterwards); the species constants in place
  // (set_species_constants; nothing reads them during the permute).
  // Run by every thread on its own range, so each thread writes (and finds in its cache) the
  // particles it is about to own: the partition follows the list order closely.
  const bool logging = logs_contacts();
  const std::size_t ns = static_cast<std::size_t>(nslots_);
  const bool costs = nthreads_ > 1;  // the particle costs of the partition (6a)
  for (int k = k0; k < k1; ++k) {
    const std::size_t src = static_cast<std::size_t>(order_[k]);
    pos_s_[k] = pos_[src];
    vel_s_[k] = vel_[src];
    omg_s_[k] = omg_[src];
    frc_s_[k] = frc_[src];
    trq_s_[k] = trq_[src];
    const int sp = spc_[src];
    spc_s_[k] = sp;
    id_s_[k] = id_[src];
    cell_s_[k] = cell_of_[src];
    set_species_constants(static_cast<std::size_t>(k), sp);
    const std::uint32_t mask = ns > 0 ? wmask_[src] : 0u;
    if (costs) pcost_[k] = kParticleCost + kWallCost * (mask ? std::popcount(mask) : 0);
    if (ns > 0) {
      // Wall history: only the touching slots (mask bits) carry data, and only they are
      // copied (the mask is the record of which slots touch: whist_'s comment). Writing
      // touching = 0 into the others had cost a third of the permute on 30-3: three cache
      // lines a particle, in a buffer larger than L2.
      scratch_m_[k] = mask;
      for (std::uint32_t b = mask; b != 0; b &= b - 1) {
        const std::size_t q = static_cast<std::size_t>(std::countr_zero(b));
        scratch_h_[k * ns + q] = whist_[src * ns + q];
        if (logging) scratch_l_[k * ns + q] = wlog_[src * ns + q];
      }
    }
  }
}

void Simulation::swap_permuted() {
  const bool logging = logs_contacts();
  pos_.swap(pos_s_);
  vel_.swap(vel_s_);
  omg_.swap(omg_s_);
  frc_.swap(frc_s_);
  trq_.swap(trq_s_);
  spc_.swap(spc_s_);
  id_.swap(id_s_);
  cell_of_.swap(cell_s_);
  if (nslots_ > 0) {
    whist_.swap(scratch_h_);
    wmask_.swap(scratch_m_);
    if (logging) wlog_.swap(scratch_l_);
  }
}

void Simulation::build_rows(int i0, int i1, std::vector<std::int32_t>& out) {
  // 4. Half list of rows [i0, i1); row_[i] = offset in out (made global by the caller).
  // Small-small pairs: own cell (j > i) + 13 forward cells (all j > i). Pairs with a large
  // particle: in the large particle's row, from a wider cell range; large-large pairs by
  // brute force. The particles are sorted by cell, grid axis x fastest (x y z: the grid's
  // axes, physical axes Grid::ax), so the cells x-1 .. x+1 of one (y, z) are one run of
  // particle indices: the 13 forward cells are 5 runs (own cell's j > i
  // with x+1; the three x-neighbours of (y+1, z), (y-1, z+1), (y, z+1), (y+1, z+1)), taken in
  // the order of the cells, and each run is tested in a branch-free loop (as a branch, the
  // distance test was mispredicted on a large share of the candidates).
  const Grid& g = grid_;
  const int nx = g.nx, ny = g.ny, nz = g.nz;
  const double h = g.h, rsplit = g.rsplit, rsmall = g.rsmall;
  const double sk = skin_;
  const Vec3* __restrict px = pos_.data();
  const double* __restrict pr = rad_.data();
  const std::int32_t* cs = cell_start_.data();
  std::size_t n = 0;  // entries written to out
  // Row i's candidates j in [j0, j1): kept when the spheres with the skin overlap and (small
  // only) j is not large.
  auto run = [&](const Vec3& xi, double ri, int j0, int j1, bool small_only) {
    if (j1 <= j0) return;
    if (out.size() < n + static_cast<std::size_t>(j1 - j0))
      out.resize(std::max(2 * out.size(), n + static_cast<std::size_t>(j1 - j0) + 4096));
    std::int32_t* __restrict o = out.data();
    for (int j = j0; j < j1; ++j) {
      const Vec3 d = xi - px[j];
      const double s = ri + pr[j] + sk;
      const bool keep = (dot(d, d) < s * s) & (!small_only | !(pr[j] > rsplit));
      o[n] = j;
      n += static_cast<std::size_t>(keep);
    }
  };
  for (int i = i0; i < i1; ++i) {
    row_[i] = static_cast<std::int32_t>(n);
    const Vec3 xi = px[i];
    const double ri = pr[i];
    const int c = cell_of_[i];
    const int cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
    const int xlo = std::max(0, cx - 1), xhi = std::min(nx - 1, cx + 1);
    if (!(ri > rsplit)) {
      run(xi, ri, i + 1, cs[c + 1 + (cx + 1 < nx ? 1 : 0)], true);
      static const int dyz[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
      for (const auto& o : dyz) {
        const int y = cy + o[0], z = cz + o[1];
        if (y < 0 || y >= ny || z >= nz) continue;
        const int base = (z * ny + y) * nx;
        run(xi, ri, cs[base + xlo], cs[base + xhi + 1], true);
      }
    } else {
      const int reach = static_cast<int>(std::ceil((ri + rsmall + sk) / h));
      const int rxlo = std::max(0, cx - reach), rxhi = std::min(nx - 1, cx + reach);
      for (int z = std::max(0, cz - reach); z <= std::min(nz - 1, cz + reach); ++z)
        for (int y = std::max(0, cy - reach); y <= std::min(ny - 1, cy + reach); ++y) {
          const int base = (z * ny + y) * nx;
          run(xi, ri, cs[base + rxlo], cs[base + rxhi + 1], true);
        }
      for (const int j : large_)
        if (j > i) run(xi, ri, j, j + 1, false);
    }
  }
  out.resize(n);
}

void Simulation::rebuild() {
  // Outside a parallel region (start of a region of steps): a team of its own.
#pragma omp parallel num_threads(nthreads_)
  {
    TeamBarrier barrier{bar_, nthreads_, passive_wait_, bar_.sense()};
    rebuild_team(omp_get_thread_num(), barrier);
  }
}

// Rebuild by the whole team (every thread calls it, with the team's barrier). Serial parts
// (thread 0): the counting sort of the cells, the list offsets, the partitions' splits;
// everything else by every thread on a contiguous range: the first pass over the contacts and
// positions, the cells, the permute, the list build, the matching of the contacts in progress
// and the row costs, the foreign lists and the refill of the history pools. The list is the
// concatenation of the threads' ranges in order, i.e. the same list as one thread builds: the
// result does not depend on the number of threads that rebuilt it. Returns with thread 0
// possibly still ending the unmatched contacts: the caller's next barrier orders it.
template <class B>
void Simulation::rebuild_team(int tid, B& barrier) {
  const int T = nthreads_;
  const bool logging = logs_contacts();
  const std::size_t N = pos_.size();
  if (tid == 0) {
    if (t_rebuild_ < t_) t_rebuild_ = t_;
    ++rebuilds_;
    cell_of_.resize(N);
  }
  rebuild_scan(tid);  // 1.
  barrier();
  if (tid == 0) pool_.resize(T);  // the pools of the new partition (read again in 7)
  if (N == 0) {
    if (tid == 0) {
      carried_.clear();
      row_.assign(1, 0);
      nbr_.clear();
      hidx_.clear();
      row_split_.assign(nthreads_ + 1, 0);
      part_split_.assign(nthreads_ + 1, 0);
      list_valid_ = true;
    }
    barrier();
    return;
  }
  // 2. The grid (every thread the same), the cell of each of this thread's slots.
  Grid g;
  Vec3 lo;
  if (!rebuild_grid(g, lo)) {
    if (tid == 0) {
      carried_.clear();  // not matched: the list is kept or emptied
      rebuild_runaway();
    }
    barrier();
    return;
  }
  // Every parallel stage takes rows / slots [N t / T, N (t+1) / T) (close to the partition
  // that comes out of 6).
  const int i0 = static_cast<int>(N * tid / T), i1 = static_cast<int>(N * (tid + 1) / T);
  {
    const double h = g.h;
    const int nx = g.nx, ny = g.ny;
    auto cell_coord = [&](double v, double o) { return static_cast<int>((v - o) / h); };
    auto comp = [](const Vec3& v, int a) { return a == 0 ? v.x : a == 1 ? v.y : v.z; };
    const int a0 = g.ax[0], a1 = g.ax[1], a2 = g.ax[2];
    const double o0 = comp(lo, a0), o1 = comp(lo, a1), o2 = comp(lo, a2);
    for (int i = i0; i < i1; ++i)
      cell_of_[i] = (cell_coord(comp(pos_[i], a2), o2) * ny + cell_coord(comp(pos_[i], a1), o1)) * nx +
                    cell_coord(comp(pos_[i], a0), o0);
  }
  barrier();
  if (tid == 0) rebuild_order(g);  // 3.
  barrier();
  rebuild_permute(i0, i1);
  {
    RbPart& R = rbp_[tid];
    for (std::size_t u = 0; u < R.carried.size(); ++u) carried_[R.offset + u] = &R.carried[u];
  }
  barrier();
  if (tid == 0) {
    swap_permuted();
    partition_particles();  // 6a (the particle split: for the row costs of 5)
  }
  barrier();
  // 4. The list, rows [i0, i1) by thread t, into its own buffer.
  build_rows(i0, i1, tnbr_[tid]);
  barrier();
  if (tid == 0) {
    std::size_t M = 0;
    for (int q = 0; q < T; ++q) {
      tbase_[q] = static_cast<std::int32_t>(M);
      M += tnbr_[q].size();
    }
    nbr_.resize(M);
    row_[N] = static_cast<std::int32_t>(M);
    cidx_.resize(M);  // each thread sets its rows' entries (below)
    // Contacts in progress bucketed by the smaller id (for the matching below).
    if (!carried_.empty()) {
      std::vector<std::int32_t>& cs = carried_start_;
      cs.assign(N + 1, 0);
      for (const Carried* c : carried_) ++cs[std::min(c->id_a, c->id_b) + 1];
      for (std::size_t i = 0; i < N; ++i) cs[i + 1] += cs[i];
      carried_slot_.resize(carried_.size());
      scratch_i_.assign(cs.begin(), cs.end() - 1);
      for (std::size_t k = 0; k < carried_.size(); ++k)
        carried_slot_[scratch_i_[std::min(carried_[k]->id_a, carried_[k]->id_b)]++] = static_cast<std::int32_t>(k);
    }
  }
  barrier();
  {
    // The thread's rows into the global list; 5. match the contacts in progress to their
    // new list entries: cidx_[k] = index in carried_, or -1; 6b. the rows' costs.
    const std::int32_t base = tbase_[tid];
    std::copy(tnbr_[tid].begin(), tnbr_[tid].end(), nbr_.begin() + base);
    std::fill(cidx_.begin() + base, cidx_.begin() + base + static_cast<std::ptrdiff_t>(tnbr_[tid].size()), -1);
    for (int i = i0; i < i1; ++i) row_[i] += base;
    const bool matching = !carried_.empty(), costs = T > 1;
    const std::vector<std::int32_t>& cs = carried_start_;
    for (int i = i0; i < i1; ++i) {
      const int k1 = i + 1 < i1 ? row_[i + 1] : base + static_cast<int>(tnbr_[tid].size());
      int lo_p = 0, hi_p = 0;  // the particle range of row i's owner
      double c = 0;
      if (costs) {
        const auto o = std::upper_bound(part_split_.begin() + 1, part_split_.end(), i);
        hi_p = *o;
        lo_p = *(o - 1);
        c = kRowCost + kEntryCost * (k1 - row_[i]);
      }
      for (int k = row_[i]; k < k1; ++k) {
        if (matching) {
          const int a = id_[i], b = id_[nbr_[k]];
          const int l = std::min(a, b), u = std::max(a, b);
          for (int q = cs[l]; q < cs[l + 1]; ++q) {
            const Carried& cc = *carried_[carried_slot_[q]];
            if (std::max(cc.id_a, cc.id_b) != u) continue;
            cidx_[k] = carried_slot_[q];
            break;
          }
        }
        if (costs) {
          c += cidx_[k] >= 0 ? kContactCost : 0.0;
          c += (nbr_[k] < lo_p || nbr_[k] >= hi_p) ? kRemoteCost : 0.0;
        }
      }
      if (costs) row_cost_[i] = c;
    }
  }
  barrier();
  if (tid == 0) {
    partition_rows();  // 6c.
    hidx_.resize(nbr_.size());
  }
  barrier();
  // 7. Carry the history of the matched contacts into the pools of the new partition, in
  // list order (slot q of thread t's pool: its q-th touching entry). Thread t fills its own
  // (and marks its other entries not touching); with it, its foreign list (the other threads'
  // particles its rows write to: build_foreign_of).
  {
    HistPool& P = pool_[tid];
    if (T > 1) foreign_begin(tid);
    for (int i = row_split_[tid]; i < row_split_[tid + 1]; ++i) {
      if (T > 1) foreign_add(tid, i);
      for (int k = row_[i]; k < row_[i + 1]; ++k) {
        if (T > 1) foreign_add(tid, nbr_[k]);
        hidx_[k] = -1;
        if (cidx_[k] < 0) continue;
        Carried& c = *carried_[cidx_[k]];
        ContactHist hh = *c.h;
        if (c.id_a != id_[i]) {  // orientation flipped: vectors are "on a"
          hh.spring = -hh.spring;
          hh.ftd_prev = -hh.ftd_prev;
          hh.fts_prev = -hh.fts_prev;
          hh.f_prev = -hh.f_prev;
        }
        hidx_[k] = static_cast<std::int32_t>(P.h.size());
        P.h.push_back(hh);
        if (logging) P.l.push_back(c.l ? *c.l : LogHist{});
        c.id_a = -1;  // matched
      }
    }
    if (T > 1) foreign_end(tid);
    // Room for the contacts that start before the next rebuild (no allocation in the loop in
    // the steady state: capacity is kept across rebuilds).
    const std::size_t want = P.h.size() + P.h.size() / 4 + 64;
    P.h.reserve(want);
    if (logging) P.l.reserve(want);
    P.free.reserve(want);
  }
  // Reference positions of the displacement test, for this thread's particles.
  std::copy(pos_.begin() + part_split_[tid], pos_.begin() + part_split_[tid + 1], xref_.begin() + part_split_[tid]);
  barrier();
  if (T > 1) {  // the particles the rows of two or more threads write to (every fseen_ is set)
    foreign_mark_shared(part_split_[tid], part_split_[tid + 1]);
    barrier();
    foreign_split(tid);  // (the step's barrier after the rebuild: before the pair loop)
  }
  if (tid == 0) {
    if (!carried_.empty()) end_unmatched(logging);
    list_valid_ = true;
  }
}

void Simulation::end_unmatched(bool logging) {
  // A contact whose pair left the list (it separated by more than the skin within one
  // step): end it here, as the pair loop would have.
  const std::size_t N = pos_.size();
  bool unmatched = false;
  for (const Carried* c : carried_) unmatched |= c->id_a >= 0;
  if (!unmatched) return;
  std::vector<std::int32_t> where(N);
  for (std::size_t i = 0; i < N; ++i) where[id_[i]] = static_cast<std::int32_t>(i);
  for (Carried* cp : carried_) {
    Carried& c = *cp;
    if (c.id_a < 0) continue;
    const std::size_t i = where[c.id_a], j = where[c.id_b];
    const Vec3 d = pos_[i] - pos_[j];
    const Vec3 n = d * (1.0 / norm(d));
    const Vec3 vrel = (vel_[i] - vel_[j]) - cross(rad_[i] * omg_[i] + rad_[j] * omg_[j], n);
    EnergyAcc& acc = racc_;
    LogHist none{};
    LogHist& l = c.l ? *c.l : none;
    ContactHist& h = *c.h;
    with_law(scene_.normal_law, [&](auto law) {
      using L = decltype(law);
      if (scene_.effects.tangential) {
        if (logging && scene_.effects.friction_log) end_contact<Flags<true, false, true, false, L, true>>(n, vrel, dt_, h, &l, acc);
        else if (logging) end_contact<Flags<true, false, true, false, L>>(n, vrel, dt_, h, &l, acc);
        else end_contact<Flags<true, false, false, false, L>>(n, vrel, dt_, h, nullptr, acc);
      } else {
        if (logging) end_contact<Flags<false, false, true, false, L>>(n, vrel, dt_, h, &l, acc);
        else end_contact<Flags<false, false, false, false, L>>(n, vrel, dt_, h, nullptr, acc);
      }
    });
    const PairParams& p = pp_[spc_[i] * ns_ + spc_[j]];
    if (logging && p.log_type >= 0) {
      tev_[0].push_back(make_event(l, t_rebuild_, c.id_a, c.id_b, spc_[i], spc_[j], p.log_type));
      tkey_[0].push_back(kKeyRebuild | tkey_[0].size());
    }
  }
}

}  // namespace millsim::dem
