#pragma once
// Part of the step path's translation unit (dem/step/step_loop.cpp): the walls. The particles
// of a thread's range that may touch a wall of the mill (wall_candidates: wall_forces' tests,
// vectorised and cloned, the flags compacted 8 a word), the geometry of the drum's shell and
// end caps (mill_shell_caps), a particle's wall forces against the mill, its lifters and the
// planes, one contact at a time (Simulation::wall_forces<F>), and the shell and caps of a mill
// without lifters in batches through the pair loop's contact step (wall_forces_mill<F>,
// pair_batch.hpp; the same bits). Instantiated for every kernel by run_steps<F>. Enters: a
// thread's particles, the drum's speed and angle; leaves: their wall forces, torques and
// rolling torques, the wall records and masks, the energy blocks (wacc_: wall work,
// dissipation, the motor's torque integral), the events of the wall contacts that end, the
// largest excursion. Hot: part of every step's part D (the phase time "walls").
#ifndef MILLSIM_DEM_STEP_TU
#error "a part of the step path's translation unit: included by dem/step/step_loop.cpp only"
#endif
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "dem/simulation.hpp"
#include "dem/step/pair_batch.hpp"
#include "dem/step/shared.hpp"

namespace millsim::dem {
namespace {

// The mill's shell and end caps for a particle at x (radius r, touching wall slots mask):
// each wall it may touch, in slot order, as visit(slot, n, delta, rc, vw) — n the unit normal
// from the wall to the particle, delta the overlap (<= 0: apart), rc the contact point on the
// wall, vw the wall's velocity there (the drum turns at om about z). The shell is the inner
// cylinder treated locally as a plane (R* = R of the particle). Updates the largest
// excursion of a centre beyond the vessel (radially, axially).
template <class Visit>
[[gnu::always_inline]] inline void mill_shell_caps(const Vec3& x, double r, std::uint32_t mask, double R,
                                                   double hl, double om, double& excursion, Visit&& visit) {
  const double rxy2 = x.x * x.x + x.y * x.y;
  if (rxy2 > (R - r) * (R - r) || (mask & (1u << kSlotShell))) {
    const double rxy = std::sqrt(rxy2);
    const double inv = rxy > 0 ? 1.0 / rxy : 0.0;
    const Vec3 n{-x.x * inv, -x.y * inv, 0.0};
    const Vec3 rc{x.x * inv * R, x.y * inv * R, x.z};
    visit(kSlotShell, n, rxy + r - R, rc, Vec3{-om * rc.y, om * rc.x, 0.0});
    const double exc = rxy - R;
    if (exc > excursion) excursion = exc;
  }
  // End caps z = -L/2 and z = +L/2, rotating with the drum.
  const Vec3 vcap{-om * x.y, om * x.x, 0.0};
  if (x.z - r < -hl || (mask & (1u << kSlotCapLo)))
    visit(kSlotCapLo, Vec3{0, 0, 1}, -hl - (x.z - r), Vec3{x.x, x.y, -hl}, vcap);
  if (x.z + r > hl || (mask & (1u << kSlotCapHi)))
    visit(kSlotCapHi, Vec3{0, 0, -1}, x.z + r - hl, Vec3{x.x, x.y, hl}, vcap);
  const double ez = std::fabs(x.z) - hl;
  if (ez > excursion) excursion = ez;
}

// The particles of [p0, p1) that may touch a wall of the mill: near the shell (R), a lifter's
// tip circle (Rl) or an end cap (z = -hl, +hl), or touching a wall slot (wmask) — wall_forces'
// tests, same expressions — written to cand in index order; returns their number. The tests
// in a vectorised loop (flags), then a scalar pass compacts the flagged. Most of the bed is
// in none: visiting every particle was a branchy pass.
MILLSIM_CLONES int wall_candidates(int p0, int p1, const Vec3* __restrict pos,
                                   const double* __restrict rad, const std::uint32_t* __restrict wmask,
                                   double R, double Rl, double hl, int* __restrict cand) {
  constexpr int kChunk = 256;
  alignas(64) std::uint8_t flag[kChunk];
  int nc = 0;
  for (int ib = p0; ib < p1; ib += kChunk) {
    const int m = std::min(p1 - ib, kChunk);
    const double* __restrict px = &pos[ib].x;  // Vec3 = 3 doubles (vec3.hpp)
    const double* __restrict rr = rad + ib;
    const std::uint32_t* __restrict wm = wmask + ib;
#pragma omp simd
    for (int u = 0; u < m; ++u) {
      const double x = px[3 * u], y = px[3 * u + 1], z = px[3 * u + 2];
      const double r = rr[u];
      const double rxy2 = x * x + y * y;
      flag[u] = static_cast<std::uint8_t>((wm[u] != 0) | (rxy2 > (R - r) * (R - r)) |
                                          (rxy2 > (Rl - r) * (Rl - r)) | (z - r < -hl) | (z + r > hl));
    }
    for (int u = m; u < (m + 7) / 8 * 8; ++u) flag[u] = 0;
    // Compaction, 8 flags (bytes of 0 or 1) a word: most of the bed is near no wall, so most
    // words are 0 and cost one load and one branch. (One flag at a time, the pass was half of
    // the function: perf annotate on 30-3.) On a little-endian CPU flag u + b is bit 8 b of
    // the word, so the lowest set bit, cleared in turn, gives the flags in index order.
    for (int u = 0; u < m; u += 8) {
      std::uint64_t word;
      std::memcpy(&word, flag + u, 8);
      if constexpr (std::endian::native == std::endian::little) {
        while (word != 0) {
          cand[nc++] = ib + u + (std::countr_zero(word) >> 3);
          word &= word - 1;
        }
      } else if (word != 0) {
        for (int b = 0; b < 8; ++b) {
          cand[nc] = ib + u + b;
          nc += flag[u + b];
        }
      }
    }
  }
  return nc;
}

}  // namespace

template <class F>
void Simulation::wall_forces(std::size_t i, int tid, double t, double om, double phi, EnergyAcc& acc,
                             double& excursion) {
  const Vec3 x = pos_[i], v = vel_[i], w = omg_[i];
  const double r = rad_[i];
  const int s = spc_[i];
  ContactHist* wh = &whist_[i * nslots_];
  LogHist* wl = F::log ? &wlog_[i * nslots_] : nullptr;
  std::uint32_t mask = wmask_[i];  // bit q: wall slot q touching (avoids loading wh)
  Vec3 f{}, tq{};
  double roll = 0;
  // One wall contact (or its end); b is the wall, n from the wall to the particle.
  auto contact = [&](int slot, int wtype, const Vec3& n, double delta, const Vec3& rc,
                     const Vec3& vw, bool drum) __attribute__((always_inline)) {
    ContactHist& h = wh[slot];
    const Vec3 vrel = v - r * cross(w, n) - vw;
    const PairParams& p = wp_[s * n_wall_types_ + wtype];
    const bool touching = (mask >> slot) & 1u;  // the slot's records are valid only if set
    if (delta <= 0) {
      if (touching) {
        acc.w_wall += 0.5 * dot(h.f_prev, vw) * dt_;
        end_contact<F>(n, vrel, dt_, h, F::log ? &wl[slot] : nullptr, acc);
        mask &= ~(1u << slot);
        if constexpr (F::log) {
          if (p.log_type >= 0) {
            const LogHist& l = wl[slot];
            tev_[tid].push_back(make_event(l, t, id_[i], -1 - slot, s, -1, p.log_type));
            tkey_[tid].push_back(wall_key(i, slot));
          }
        }
      }
      return;
    }
    if (!touching) h.touching = 0;  // a contact begins: eval_contact starts from empty records
    const ContactOut o = eval_contact<F>(p, n, delta, vrel, dt_, t, h,
                                         F::log ? &wl[slot] : nullptr, acc);
    acc.w_wall += 0.5 * dot(h.f_prev + o.force, vw) * dt_;  // trapezoid, contact.hpp
    h.f_prev = o.force;
    mask |= 1u << slot;
    if (drum) acc.torque += cross(rc, o.force).z * dt_;  // ∫ torque dt
    f += o.force;
    if constexpr (F::tangential) tq -= r * cross(n, o.ft);
    if constexpr (F::rolling) {
      roll += p.mu_r * std::fabs(o.fn) * r;
      if constexpr (F::channels) log_rolling(wl[slot], p.mu_r * std::fabs(o.fn), w, r, Vec3{}, 0.0, dt_);
    }
  };
  int base = 0;
  if (scene_.mill.enabled) {
    const auto& m = scene_.mill;
    const double R = m.radius, hl = 0.5 * m.length;
    mill_shell_caps(x, r, mask, R, hl, om, excursion,
                    [&](int slot, const Vec3& n, double delta, const Vec3& rc, const Vec3& vw) {
                      contact(slot, slot == kSlotShell ? shell_wt_ : 0, n, delta, rc, vw, true);
                    });
    base = 3;
    if (scene_.effects.lifters) {
      const auto& L = m.lifters;
      bool used[2] = {false, false};
      auto geom = [&](int k, Vec3& n, double& delta, Vec3& rc) { lifter_geometry(m, phi, k, x, r, n, delta, rc); };
      const double rxy2 = x.x * x.x + x.y * x.y;
      if (rxy2 > (R - L.height - r) * (R - L.height - r) || (mask & (3u << kSlotLifter))) {
        for (int k = 0; k < L.count; ++k) {
          Vec3 n, rc;
          double delta;
          geom(k, n, delta, rc);
          int slot = -1;
          for (int q = 0; q < 2; ++q)
            if (((mask >> (kSlotLifter + q)) & 1u) && wh[kSlotLifter + q].key == k) slot = q;
          if (delta <= 0 && slot < 0) continue;
          if (slot < 0)
            for (int q = 0; q < 2; ++q)
              if (!((mask >> (kSlotLifter + q)) & 1u) && !used[q]) { slot = q; break; }
          if (slot < 0) continue;  // a third simultaneous lifter contact: not possible here
          used[slot] = true;
          contact(kSlotLifter + slot, 0, n, delta, rc, Vec3{-om * rc.y, om * rc.x, 0.0}, true);
          wh[kSlotLifter + slot].key = k;
        }
      }
      for (int q = 0; q < 2; ++q)
        if (!used[q] && (mask & (1u << (kSlotLifter + q)))) {
          Vec3 n, rc;
          double delta;
          geom(wh[kSlotLifter + q].key, n, delta, rc);
          contact(kSlotLifter + q, 0, n, std::min(delta, 0.0), rc, Vec3{-om * rc.y, om * rc.x, 0.0}, true);
        }
      base = 5;
    }
  }
  const int wt0 = scene_.mill.enabled ? 1 : 0;
  for (std::size_t p = 0; p < scene_.planes.size(); ++p) {
    const Plane& pl = scene_.planes[p];
    const double dist = dot(x - pl.point, pl.normal);
    const int slot = base + static_cast<int>(p);
    if (dist < r || (mask & (1u << slot)))
      contact(slot, wt0 + static_cast<int>(p), pl.normal, r - dist, x - dist * pl.normal, pl.velocity, false);
  }
  wmask_[i] = mask;
  frc_[i] += f;
  if constexpr (F::tangential) trq_[i] += tq;
  if constexpr (F::rolling) roll_[i] += roll;
}

template <class F>
void Simulation::wall_forces_mill(const int* cand, int nc, int tid, double t, double om,
                                  EnergyAcc* bacc, double& excursion) {
  // wall_forces for the shell and the two end caps, in three stages per batch of particles:
  // (1) per particle, in slot order, the geometry of each wall it may touch (wall_forces'
  // tests and expressions) and the gathered inputs of each touching contact; (2) the contact
  // step of the batch (contact_step, vectorised; eval_contact's operations); (3) the results
  // applied in the order wall_forces applies them (per particle, slot by slot: history,
  // energies, wall work, torque, end of contacts, its force sums), so every sum is made in
  // the same order: bit-identical to wall_forces. (A candidate with no wall contact at all
  // is not written back; wall_forces adds its zero sums, which can only turn a -0.0 force
  // component into +0.0.)
  const auto& mill = scene_.mill;
  const double R = mill.radius, hl = 0.5 * mill.length;
  const double dt = dt_;
  const int shell_wt = shell_wt_;
  struct Item {
    int i, slot, m;  // particle, wall slot, index in the Soa (-1: the contact ends)
    bool first;
    Vec3 n, vrel, rc, vw;
    const PairParams* p;
  };
  constexpr int kItems = kBatch;  // at most 3 per particle: a batch holds >= 42 particles
  constexpr int kWallAhead = 6;   // candidates ahead (3 and 12 gave the same)
  Item it[kItems];
  Soa S;
  int ni = 0, m = 0;
  auto apply = [&]() {
    batch_step<F, false>(S, m, dt);
    int cur = -1;
    std::uint32_t mask = 0;
    Vec3 f{}, tq{};
    double roll = 0;
    // The energies of the particles of block b go to bacc[b] (Simulation::wacc_).
    BlockAcc ba{bacc, kBlockShift};
    EnergyAcc& acc = ba.acc;
    auto flush = [&]() {
      if (cur < 0) return;
      wmask_[cur] = mask;
      frc_[cur] += f;
      if constexpr (F::tangential) trq_[cur] += tq;
      if constexpr (F::rolling) roll_[cur] += roll;
      f = Vec3{};
      tq = Vec3{};
      roll = 0;
    };
    for (int e = 0; e < ni; ++e) {
      const Item& c = it[e];
      if (c.i != cur) {
        flush();
        cur = c.i;
        mask = wmask_[cur];
        ba.at(cur);
      }
      ContactHist& h = whist_[static_cast<std::size_t>(c.i) * nslots_ + c.slot];
      LogHist* lh = F::log ? &wlog_[static_cast<std::size_t>(c.i) * nslots_ + c.slot] : nullptr;
      if (c.m < 0) {  // wall_forces' contact(), delta <= 0 and touching
        acc.w_wall += 0.5 * dot(h.f_prev, c.vw) * dt;
        end_contact<F>(c.n, c.vrel, dt, h, lh, acc);
        mask &= ~(1u << c.slot);
        if constexpr (F::log) {
          if (c.p->log_type >= 0) {
            tev_[tid].push_back(make_event(*lh, t, id_[c.i], -1 - c.slot, spc_[c.i], -1, c.p->log_type));
            tkey_[tid].push_back(wall_key(c.i, c.slot));
          }
        }
        continue;
      }
      // eval_contact's updates, from the batch's results.
      const int u = c.m;
      const Vec3 force = apply_step<F>(S, u, c.first, c.p->m_R, t, h, lh, acc);
      // wall_forces' contact() after eval_contact.
      acc.w_wall += 0.5 * dot(h.f_prev + force, c.vw) * dt;  // trapezoid, contact.hpp
      h.f_prev = force;
      mask |= 1u << c.slot;
      acc.torque += cross(c.rc, force).z * dt;  // ∫ torque dt (shell and caps turn with the drum)
      f += force;
      const double r = rad_[c.i];
      if constexpr (F::tangential) tq -= r * Vec3{S.cx[u], S.cy[u], S.cz[u]};  // r (n x ft)
      if constexpr (F::rolling) {
        roll += c.p->mu_r * std::fabs(S.fn[u]) * r;
        if constexpr (F::channels) log_rolling(*lh, c.p->mu_r * std::fabs(S.fn[u]), omg_[c.i], r, Vec3{}, 0.0, dt);
      }
    }
    flush();
    ba.done();
    ni = 0;
    m = 0;
  };
  for (int e = 0; e < nc; ++e) {
    if (ni + 3 > kItems) apply();
    // The wall records of the candidate kWallAhead places on, requested now: on a large bed
    // the slots (3 x 128 bytes a particle, and the logs) are not in the caches, and the
    // gather's first load of a touching slot waited on memory (3-1.5, 1 thread: the walls
    // 10.3 -> 7.8 % of a step; 30-3 and 5-3 level). Only the slots the mask says touch.
    if (e + kWallAhead < nc) {
      const std::size_t i2 = static_cast<std::size_t>(cand[e + kWallAhead]), ns = static_cast<std::size_t>(nslots_);
      for_each_wall_slot(&wmask_[i2], 1, ns, [&](std::size_t q) {
        const std::size_t s2 = i2 * ns + q;
        const char* hp = reinterpret_cast<const char*>(&whist_[s2]);
        __builtin_prefetch(hp, 1, 3);
        __builtin_prefetch(hp + 64, 1, 3);  // ContactHist: two lines
        if constexpr (F::log) __builtin_prefetch(&wlog_[s2], 1, 3);
      });
    }
    const int i = cand[e];
    const Vec3 x = pos_[i], v = vel_[i], w = omg_[i];
    const double r = rad_[i];
    const std::uint32_t mask = wmask_[i];
    const PairParams* pm = &wp_[static_cast<std::size_t>(spc_[i]) * n_wall_types_];  // wall type 0: the mill
    const ContactHist* wh = &whist_[static_cast<std::size_t>(i) * nslots_];
    // One wall contact (wall_forces' contact()): an item, gathered into the Soa if touching.
    auto contact = [&](int slot, const Vec3& n, double delta, const Vec3& rc,
                       const Vec3& vw) __attribute__((always_inline)) {
      const ContactHist& h = wh[slot];
      const Vec3 vrel = v - r * cross(w, n) - vw;
      const PairParams* const p = slot == kSlotShell ? pm + shell_wt : pm;  // the shell's type (curved or 0)
      if (delta <= 0) {
        if ((mask >> slot) & 1u) it[ni++] = Item{i, slot, -1, false, n, vrel, rc, vw, p};
        return;
      }
      const bool fresh = ((mask >> slot) & 1u) == 0;
      it[ni++] = Item{i, slot, m, fresh, n, vrel, rc, vw, p};
      S.dx[m] = n.x; S.dy[m] = n.y; S.dz[m] = n.z;
      S.dvx[m] = vrel.x; S.dvy[m] = vrel.y; S.dvz[m] = vrel.z;
      S.delta[m] = delta;
      S.kn[m] = p->kn; S.cn[m] = p->cn;
      if constexpr (F::law::extra) { S.c3[m] = p->c3; S.c4[m] = p->c4; }
      S.fnd[m] = fresh ? 0.0 : h.fnd_prev;
      if constexpr (F::law::memory) { S.unp[m] = fresh ? 0.0 : h.un; S.dmx[m] = fresh ? 0.0 : h.dmax; }
      if constexpr (F::tangential) {
        S.kt[m] = p->kt; S.ct[m] = p->ct; S.mus[m] = p->mu_s;
        if (fresh) {  // eval_contact: h = ContactHist{}
          S.sx[m] = S.sy[m] = S.sz[m] = 0;
          S.tdx[m] = S.tdy[m] = S.tdz[m] = 0;
          S.tsx[m] = S.tsy[m] = S.tsz[m] = 0;
          S.ut[m] = 0;
        } else {
          S.sx[m] = h.spring.x; S.sy[m] = h.spring.y; S.sz[m] = h.spring.z;
          S.tdx[m] = h.ftd_prev.x; S.tdy[m] = h.ftd_prev.y; S.tdz[m] = h.ftd_prev.z;
          S.tsx[m] = h.fts_prev.x; S.tsy[m] = h.fts_prev.y; S.tsz[m] = h.fts_prev.z;
          S.ut[m] = h.ut_prev;
        }
      }
      ++m;
    };
    mill_shell_caps(x, r, mask, R, hl, om, excursion, contact);  // wall_forces' geometry
  }
  apply();
}

}  // namespace millsim::dem
