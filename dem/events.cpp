// The impact log and the spectrum. After each step region the events the threads gathered
// (per thread, each with its key) are merged into the order one thread makes
// (process_events, which also adds the region's energy blocks to the ledger's totals), then
// each one is counted, kept (collect_all) or binned into the sampled Spectrum by window, feed
// class and contact type (emit, bin_event; raw rows). Also the spectrum's class tables
// (init_spectrum) and the contacts still open at the end of sampling, emitted as if they
// ended now (flush_open_contacts).
// Enters: the threads' event buffers and keys (tev_, tkey_) and energy blocks (pacc_, wacc_,
// racc_, texc_). Leaves: events_, raw_rows_, the Spectrum's sums, energy_, torque_int_,
// max_excursion_. Not hot: once per region of at most 1000 steps (the phase time "events").
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dem/simulation.hpp"

namespace millsim::dem {

void append_event_row(std::vector<double>& rows, const ContactEvent& e) {
  const double r[kEventColumns] = {e.t_start, e.t_end, double(e.type), double(e.id_a),
                                   double(e.id_b), double(e.sp_a), double(e.sp_b), e.ed_n,
                                   e.ed_t, e.e_coll, e.f_peak, e.d_peak, e.ed_s, e.ed_r};
  rows.insert(rows.end(), r, r + kEventColumns);
}

void Simulation::init_spectrum(Spectrum& spec, int windows) const {
  spec.feed_feed_charge = scene_.feed_feed_charge;
  spec.resize(windows, n_classes_);
  // dissipated_friction only with the friction log (its channels are 0 without it).
  spec.measures_recorded = scene_.effects.friction_log ? kNumMeasures : 2;
  for (int s = 0; s < ns_; ++s) {
    const int c = feed_class_[s];
    if (c < 0) continue;
    spec.class_size[c] = 2.0 * scene_.species[s].radius;
    spec.class_mass[c] = spmass_[s];
    spec.class_count[c] = 0;
  }
  for (const int s : spc_)
    if (feed_class_[s] >= 0) spec.class_count[feed_class_[s]] += 1;
}

void Simulation::process_events() {
  // The blocks' energy sums in block order (pairs, then walls and rolling resistance, then
  // the rebuilds): the same totals for every thread count and partition.
  EnergyAcc a;
  for (EnergyAcc& b : pacc_) {
    a.add(b);
    b = EnergyAcc{};
  }
  for (EnergyAcc& b : wacc_) {
    a.add(b);
    b = EnergyAcc{};
  }
  a.add(racc_);
  racc_ = EnergyAcc{};
  energy_.d_normal += a.d_normal;
  energy_.d_tangential += a.d_tangential;
  energy_.d_sliding += a.d_sliding;
  energy_.w_wall += a.w_wall;
  energy_.d_rolling += a.d_rolling;
  torque_int_ += a.torque;
  for (int q = 0; q < nthreads_; ++q) max_excursion_ = std::max(max_excursion_, texc_[q].v);
  // The threads' events merged by (t_end, key): each buffer is in that order (a thread's
  // steps in turn; per step the rebuild's ends, its rows' in list order, its particles' walls
  // in particle and slot order; the threads' rows and particles in thread order), and no two
  // events of a step share a key, so the merge is the order of one thread.
  const int T = nthreads_;
  std::vector<std::size_t>& at = merge_at_;
  at.assign(T, 0);
  for (;;) {
    int best = -1;
    for (int q = 0; q < T; ++q) {
      if (at[q] == tev_[q].size()) continue;
      if (best < 0) { best = q; continue; }
      const ContactEvent& e = tev_[q][at[q]];
      const ContactEvent& b = tev_[best][at[best]];
      if (e.t_end < b.t_end || (e.t_end == b.t_end && tkey_[q][at[q]] < tkey_[best][at[best]])) best = q;
    }
    if (best < 0) break;
    emit(best, tev_[best][at[best]++]);
  }
  for (int q = 0; q < T; ++q) {
    tev_[q].clear();
    tkey_[q].clear();
  }
}

void Simulation::emit(int, const ContactEvent& e) {
  ++logged_;
  if (collect_all_) events_.push_back(e);
  if (sampling_ && e.type <= static_cast<int>(ContactType::FeedVessel)) {
    if (e.t_start < t_sample0_) {
      ++dropped_early_;
      return;
    }
    bin_event(e);
    if (raw_) append_event_row(raw_rows_, e);
  }
}

void Simulation::bin_event(const ContactEvent& e) {
  Spectrum& sp = *spec_;
  int w = static_cast<int>((e.t_end - t_sample0_) / window_len_);
  w = std::clamp(w, 0, sp.n_windows - 1);
  const double ed = e.ed_n + e.ed_t;            // E_d (Eq. 18)
  const double edf = ed + (e.ed_s + e.ed_r);    // E_d plus the friction work
  const auto type = static_cast<ContactType>(e.type);
  auto charge = [&](int c, double share) {
    sp.add_impact(w, EnergyMeasure::Dissipated, c, type, share * ed);
    sp.add_impact(w, EnergyMeasure::Collision, c, type, share * e.e_coll);
    if (sp.measures_recorded > 2) sp.add_impact(w, EnergyMeasure::DissipatedFriction, c, type, share * edf);
  };
  auto count = [&](int c) {
    const std::size_t k = sp.contact_index(w, c, type);
    sp.contacts[k] += 1;
    sp.ed_normal[k] += e.ed_n;
    sp.ed_tangential[k] += e.ed_t;
    sp.ed_sliding[k] += e.ed_s;
    sp.ed_rolling[k] += e.ed_r;
  };
  if (type == ContactType::FeedFeed) {
    const int ca = feed_class_[e.sp_a], cb = feed_class_[e.sp_b];
    const double sa = compliance_ ? pp_[e.sp_a * ns_ + e.sp_b].charge_a : 1.0;
    const double sb = compliance_ ? 1.0 - sa : 1.0;
    charge(ca, sa);
    charge(cb, sb);
    count(ca);
    if (cb != ca) count(cb);
  } else if (type == ContactType::FeedMedia) {
    const int c = feed_class_[e.sp_a] >= 0 ? feed_class_[e.sp_a] : feed_class_[e.sp_b];
    charge(c, 1.0);
    count(c);
  } else {
    const int c = feed_class_[e.sp_a];
    charge(c, 1.0);
    count(c);
  }
}

void Simulation::begin_sampling(Spectrum* spec, double t0, double window_len, bool raw) {
  spec_ = spec;
  t_sample0_ = t0;
  window_len_ = window_len;
  raw_ = raw;
  sampling_ = spec != nullptr;
}

void Simulation::end_sampling() { sampling_ = false; }

void Simulation::flush_open_contacts() {
  const bool logging = logs_contacts();
  if (!logging || !list_valid_) return;
  for_each_touching([&](std::size_t i, int k, const ContactHist&, const LogHist* lp) {
      const int j = nbr_[k];
      const PairParams& p = pp_[spc_[i] * ns_ + spc_[j]];
      if (p.log_type < 0 || lp == nullptr) return;
      const LogHist& l = *lp;
      emit(0, make_event(l, t_, id_[i], id_[j], spc_[i], spc_[j], p.log_type));
    });
  const std::size_t ns = static_cast<std::size_t>(nslots_);
  for_each_wall_slot(wmask_.data(), wmask_.size(), ns, [&](std::size_t k) {
    const std::size_t i = k / ns;
    const int q = static_cast<int>(k % ns);
    const int wt = q < mill_slots_ ? (q == kSlotShell ? shell_wt_ : 0) : (scene_.mill.enabled ? 1 + q - mill_slots_ : q);
    const PairParams& p = wp_[spc_[i] * n_wall_types_ + wt];
    if (p.log_type < 0) return;
    const LogHist& l = wlog_[k];
    emit(0, make_event(l, t_, id_[i], -1 - q, spc_[i], -1, p.log_type));
  });
}

}  // namespace millsim::dem
