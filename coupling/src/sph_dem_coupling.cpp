#include "sphdem/coupling/sph_dem_coupling.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Dense>
#include <omp.h>

#include "sphdem/coupling/darcy.hpp"
#include "sphdem/cell_grid.hpp"
#include "sphdem/errors.hpp"
#include "sphdem/pair_terms.hpp"  // eq 6 and eq 7: the liquid's own pair factors, with a sphere as partner j

namespace sphdem::coupling {

namespace {

void require_finite_nonnegative(const std::string& name, double value, const std::string& unit) {
  if (!(std::isfinite(value) && value >= 0.0)) throw_parameter(name, value, "must be finite and >= 0 " + unit);
}

void require_finite_positive(const std::string& name, double value, const std::string& unit) {
  if (!(std::isfinite(value) && value > 0.0)) throw_parameter(name, value, "must be finite and > 0 " + unit);
}

}  // namespace

void CouplingParameters::validate() const {
  require_finite_positive("coupling.liquid_rest_density", liquid_rest_density, "kg/m^3");
  require_finite_positive("coupling.sound_speed", sound_speed, "m/s");
  require_finite_nonnegative("coupling.kinematic_viscosity", kinematic_viscosity, "m^2/s");
  require_finite_positive("coupling.smoothing_length", smoothing_length, "m");
  require_finite_nonnegative("coupling.darcy_constant", darcy_constant, "m^2 (C of eq 19)");
  require_finite_nonnegative("coupling.viscous_multiplier", viscous_multiplier, "(k_visc)");
  require_finite_nonnegative("coupling.kozeny_carman_multiplier", kozeny_carman_multiplier, "(c_KC)");
}

CouplingParameters CouplingParameters::from_fluid(const FluidModel& fluid) {
  CouplingParameters p;
  p.liquid_rest_density = fluid.rest_density;
  p.sound_speed = fluid.sound_speed;
  p.kinematic_viscosity = fluid.kinematic_viscosity;
  p.smoothing_length = fluid.smoothing_length;
  p.clamp_negative_pressure = fluid.clamp_negative_pressure;
  return p;
}

SphDemCoupling::SphDemCoupling(const CouplingParameters& parameters, const Domain& domain)
    : params_((parameters.validate(), parameters)),
      kernel_(parameters.smoothing_length),
      eos_{parameters.liquid_rest_density, parameters.sound_speed},
      support2_(4.0 * parameters.smoothing_length * parameters.smoothing_length),
      stable_dt_(std::numeric_limits<double>::infinity()) {
  eos_.clamp_negative = params_.clamp_negative_pressure;
  max_reach_ = kernel_.support_radius();
  set_domain(domain);
}

std::string SphDemCoupling::name() const {
  return params_.drag_law == DragLaw::paper ? "SPH-DEM coupling drag bound 0.5/max_i sum_s gamma_is (eqs 7, 18-19)"
                                            : "SPH-DEM coupling drag bound 0.5/max_i sum_s gamma_is (Kozeny-Carman law)";
}

void SphDemCoupling::set_sphere_other_forces(const double* force, std::size_t count) {
  if (!force) {
    other_force_.clear();
    return;
  }
  if (count != radius_.size())
    throw_parameter("other forces count", double(count), "must equal the sphere count " + std::to_string(radius_.size()));
  for (std::size_t k = 0; k < 3 * count; ++k)
    if (!std::isfinite(force[k])) throw_parameter("other force of sphere " + std::to_string(k / 3), force[k], "must be finite");
  other_force_.assign(force, force + 3 * count);
}

void SphDemCoupling::set_dem_time_step(double dt) {
  if (!(std::isfinite(dt) && dt >= 0.0)) throw_parameter("dem.dt", dt, "must be finite and >= 0 s");
  dem_dt_ = dt;
}

namespace {
// A periodic axis must hold two pair reaches, so a liquid-sphere pair has one image within reach.
void check_periodic_lengths(const Domain& domain, double reach, const char* what) {
  for (int a = 0; a < 3; ++a) {
    if (!domain.periodic[a]) continue;
    if (!(domain.length(a) >= 2.0 * reach)) {
      std::ostringstream os;
      os << "periodic axis " << a << " must be at least 2 x " << what << " = " << 2.0 * reach
         << " m long for the liquid-sphere minimum image";
      throw_parameter("domain length", domain.length(a), os.str());
    }
  }
}
}  // namespace

void SphDemCoupling::set_domain(const Domain& domain) {
  check_periodic_lengths(domain, max_reach_, max_reach_ > kernel_.support_radius() ? "(R_max + 2h)" : "2h");
  domain_ = domain;
  for (std::size_t s = 0; s < radius_.size(); ++s) domain_.wrap(&position_[3 * s]);
  build_grid();
}

void SphDemCoupling::set_spheres(const double* position, const double* velocity, const double* radius,
                                 std::size_t count, const double* mass) {
  if (count > std::size_t(std::numeric_limits<std::int32_t>::max()))
    throw_parameter("sphere count", count, "must fit a 32-bit index");
  for (std::size_t s = 0; s < count; ++s) {
    if (!(std::isfinite(radius[s]) && radius[s] > 0.0))
      throw_parameter("radius of sphere " + std::to_string(s), radius[s], "must be finite and > 0 m");
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(position[3 * s + a]))
        throw_parameter("position of sphere " + std::to_string(s), position[3 * s + a], "must be finite");
      if (!std::isfinite(velocity[3 * s + a]))
        throw_parameter("velocity of sphere " + std::to_string(s), velocity[3 * s + a], "must be finite");
    }
    if (mass && !(mass[s] >= 0.0))
      throw_parameter("mass of sphere " + std::to_string(s), mass[s], "must be >= 0 kg (0 or inf: not moved by the DEM)");
  }
  if (mass)
    dem_mass_.assign(mass, mass + count);
  else
    dem_mass_.clear();
  other_force_.clear();  // belongs to the previous spheres
  position_.assign(position, position + 3 * count);
  velocity_.assign(velocity, velocity + 3 * count);
  // The radii rarely change between steps: the kernels are looked up again only when they do.
  const bool same_radii = radius_.size() == count && kernel_of_.size() == count &&
                          std::equal(radius_.begin(), radius_.end(), radius);
  radius_.assign(radius, radius + count);
  sphere_gradient_.assign(3 * count, 0.0);
  for (std::size_t s = 0; s < count; ++s) domain_.wrap(&position_[3 * s]);
  if (!same_radii) assign_volume_kernels();
  force_.assign(3 * count, 0.0);
  sphere_pressure_.assign(count, 0.0);
  sphere_drag_.assign(count, 0.0);
  sphere_relaxation_.assign(count, 1.0);
  sphere_density_.assign(count, params_.liquid_rest_density);
  pairs_valid_ = false;  // cached pairs belong to the previous sphere positions
  shifting_pairs_current_ = false;
  build_grid();
}

// finite_volume: each sphere's tabulated kernel, one per distinct radius (keys equal to a relative 1e-4
// share a table, built at the first radius seen: at most 3e-4 in volume), kept across calls because the
// radii rarely change; the pair reach grows to R_max + 2h. point: reach 2h, no tables.
void SphDemCoupling::assign_volume_kernels() {
  const double h = params_.smoothing_length;
  max_reach_ = 2.0 * h;
  kernel_of_.assign(radius_.size(), -1);
  if (params_.sphere_model != SphereModel::finite_volume) {
    support2_ = max_reach_ * max_reach_;
    return;
  }
  const double log_step = std::log1p(1e-4);
  for (std::size_t s = 0; s < radius_.size(); ++s) {
    if (s > 0 && radius_[s] == radius_[s - 1]) {  // the common case: one or a few sizes
      kernel_of_[s] = kernel_of_[s - 1];
      continue;
    }
    const auto key = std::llround(std::log(radius_[s]) / log_step);
    auto it = volume_kernel_index_.find(key);
    if (it == volume_kernel_index_.end()) {
      it = volume_kernel_index_.emplace(key, std::int32_t(volume_kernels_.size())).first;
      volume_kernels_.emplace_back(radius_[s], h, 1024);
    }
    kernel_of_[s] = it->second;
    max_reach_ = std::max(max_reach_, volume_kernels_[it->second].support());
  }
  support2_ = max_reach_ * max_reach_;
  check_periodic_lengths(domain_, max_reach_, "(R_max + 2h)");
}

namespace {
// Distance from x to the interval [lo, lo + w] (0 inside).
inline double gap(double x, double lo, double w) { return std::max(0.0, std::max(lo - x, x - (lo + w))); }
}  // namespace

// Linked cells at least 2h wide: a liquid particle's candidates are the cells within reach_cells_ =
// ceil(2h / width) (normally 1) of its own, rows farther than 2h skipped. Periodic axes tile the
// domain; the others span the spheres' bounding box. Sparse spheres get wider cells, so the grid stays
// O(spheres); near_cell_ marks the cells that have a sphere within reach, so a liquid particle in an
// empty neighbourhood costs one lookup.
void SphDemCoupling::build_grid() {
  const std::size_t ns = radius_.size();
  cell_start_.clear();
  cell_sphere_.clear();
  sorted_position_.clear();
  for (int a = 0; a < 3; ++a) cells_[a] = 0;
  if (ns == 0) return;
  const double support = max_reach_;
  double lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::numeric_limits<double>::infinity();
    hi[a] = -lo[a];
  }
  for (std::size_t s = 0; s < ns; ++s)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], position_[3 * s + a]);
      hi[a] = std::max(hi[a], position_[3 * s + a]);
    }
  const double max_cells = std::max(4096.0, 8.0 * double(ns));
  double width = support;  // measured: 2h beats h-wide cells with trimmed runs (row overhead)
  double n[3];
  for (;;) {
    double total = 1.0;
    for (int a = 0; a < 3; ++a) {
      if (domain_.periodic[a])
        n[a] = std::max(1.0, std::floor(domain_.length(a) / width));
      else
        n[a] = std::floor((hi[a] - lo[a]) / width) + 1.0;
      total *= n[a];
    }
    if (total <= max_cells) break;
    width *= 2.0;
  }
  for (int a = 0; a < 3; ++a) {
    cells_[a] = int(n[a]);
    if (domain_.periodic[a]) {
      cell_origin_[a] = domain_.lo[a];
      cell_width_[a] = domain_.length(a) / n[a];
    } else {
      cell_origin_[a] = lo[a];
      cell_width_[a] = width;
      reach_lo_[a] = lo[a] - support;
      reach_hi_[a] = hi[a] + support;
    }
    inv_cell_width_[a] = 1.0 / cell_width_[a];
    reach_cells_[a] = int(std::ceil(support / cell_width_[a] * (1.0 - 1e-12)));
    // A periodic axis too short for 2 reach + 1 distinct cells is searched whole.
    all_cells_[a] = domain_.periodic[a] && 2 * reach_cells_[a] + 1 > cells_[a];
  }
  const std::size_t total = std::size_t(cells_[0]) * cells_[1] * cells_[2];
  std::vector<std::int64_t> cell_of(ns);
  cell_start_.assign(total + 1, 0);
  for (std::size_t s = 0; s < ns; ++s) {
    int c[3];
    for (int a = 0; a < 3; ++a) {
      c[a] = int(std::floor((position_[3 * s + a] - cell_origin_[a]) * inv_cell_width_[a]));
      c[a] = std::min(std::max(c[a], 0), cells_[a] - 1);  // wrapped positions may round onto hi
    }
    cell_of[s] = cell_grid::flat_index(c[0], c[1], c[2], cells_);
    ++cell_start_[cell_of[s] + 1];
  }
  for (std::size_t c = 0; c < total; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_sphere_.resize(ns);
  sorted_position_.resize(3 * ns);
  std::vector<std::int64_t> cursor(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t s = 0; s < ns; ++s) {
    const std::int64_t slot = cursor[cell_of[s]]++;
    cell_sphere_[slot] = std::int32_t(s);
    for (int a = 0; a < 3; ++a) sorted_position_[3 * slot + a] = position_[3 * s + a];
  }
  near_cell_.assign(total, 0);
  for (long cz = 0; cz < cells_[2]; ++cz)
    for (long cy = 0; cy < cells_[1]; ++cy)
      for (long cx = 0; cx < cells_[0]; ++cx) {
        const std::int64_t cell = cell_grid::flat_index(cx, cy, cz, cells_);
        if (cell_start_[cell] == cell_start_[cell + 1]) continue;
        const long c[3] = {cx, cy, cz};
        long lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
          if (all_cells_[a]) {
            lo[a] = 0;
            hi[a] = cells_[a] - 1;
          } else {
            lo[a] = c[a] - reach_cells_[a];
            hi[a] = c[a] + reach_cells_[a];
            if (!domain_.periodic[a]) {
              lo[a] = std::max(lo[a], 0L);
              hi[a] = std::min(hi[a], long(cells_[a]) - 1);
            }
          }
        }
        for (long kz = lo[2]; kz <= hi[2]; ++kz)
          for (long ky = lo[1]; ky <= hi[1]; ++ky)
            for (long kx = lo[0]; kx <= hi[0]; ++kx) {
              const long w[3] = {domain_.periodic[0] ? cell_grid::wrap(kx, cells_[0]) : kx,
                                 domain_.periodic[1] ? cell_grid::wrap(ky, cells_[1]) : ky,
                                 domain_.periodic[2] ? cell_grid::wrap(kz, cells_[2]) : kz};
              near_cell_[cell_grid::flat_index(w[0], w[1], w[2], cells_)] = 1;
            }
      }
}

// Calls visit(begin, end) for contiguous ranges of cell-sorted slots that hold, once each, every sphere
// that can lie within 2h of x: per (y, z) row of cells the x-run is contiguous in memory (two runs
// where a periodic x wraps). Rows and x-cells whose distance to x is at least 2h are skipped; the
// geometry uses unwrapped cell offsets from x's own cell, so periodic images come out right.
template <class Visit>
void SphDemCoupling::for_each_candidate(const double* x, Visit&& visit) const {
  const double s2 = support2_;
  double xw[3];
  long c[3];
  for (int a = 0; a < 3; ++a) {
    xw[a] = x[a];
    if (domain_.periodic[a]) {
      const double L = domain_.length(a);
      xw[a] -= L * std::floor((xw[a] - domain_.lo[a]) / L);
    } else if (x[a] < reach_lo_[a] || x[a] > reach_hi_[a]) {
      return;
    }
    c[a] = long(std::floor((xw[a] - cell_origin_[a]) * inv_cell_width_[a]));
  }
  if (c[0] >= 0 && c[0] < cells_[0] && c[1] >= 0 && c[1] < cells_[1] && c[2] >= 0 && c[2] < cells_[2] &&
      !near_cell_[cell_grid::flat_index(c[0], c[1], c[2], cells_)])
    return;  // no sphere within reach of this cell
  auto axis_range = [&](int a, long& k0, long& k1) {
    if (all_cells_[a]) {
      k0 = 0;
      k1 = cells_[a] - 1;
    } else {
      k0 = c[a] - reach_cells_[a];
      k1 = c[a] + reach_cells_[a];
      if (!domain_.periodic[a]) {
        k0 = std::max(k0, 0L);
        k1 = std::min(k1, long(cells_[a]) - 1);
      }
    }
  };
  // Gap from x to cell k (unwrapped) along axis a; 0 when the whole periodic axis is searched.
  auto axis_gap = [&](int a, long k) {
    return all_cells_[a] ? 0.0 : gap(xw[a], cell_origin_[a] + double(k) * cell_width_[a], cell_width_[a]);
  };
  auto cell_index = [&](int a, long k) { return domain_.periodic[a] ? cell_grid::wrap(k, cells_[a]) : k; };

  long z0, z1, y0, y1, x0, x1;
  axis_range(2, z0, z1);
  axis_range(1, y0, y1);
  axis_range(0, x0, x1);
  for (long kz = z0; kz <= z1; ++kz) {
    const double gz = axis_gap(2, kz), rz = s2 - gz * gz;
    if (rz <= 0.0) continue;
    const long cz = cell_index(2, kz);
    for (long ky = y0; ky <= y1; ++ky) {
      const double gy = axis_gap(1, ky), ryz = rz - gy * gy;
      if (ryz <= 0.0) continue;
      const std::int64_t row = cell_grid::flat_index(0, cell_index(1, ky), cz, cells_);
      long a0 = x0, a1 = x1;
      if (reach_cells_[0] > 1 && !all_cells_[0]) {  // trim the x-run to cells within sqrt(s^2 - gy^2 - gz^2)
        const double rho = std::sqrt(ryz);
        a0 = std::max(a0, long(std::floor((xw[0] - rho - cell_origin_[0]) * inv_cell_width_[0])));
        a1 = std::min(a1, long(std::floor((xw[0] + rho - cell_origin_[0]) * inv_cell_width_[0])));
        if (a0 > a1) continue;
      }
      const long w0 = cell_index(0, a0), w1 = cell_index(0, a1);
      if (w0 <= w1) {
        const std::int64_t b = cell_start_[row + w0], e = cell_start_[row + w1 + 1];
        if (b < e) visit(b, e);
      } else {  // the run wraps around a periodic x
        std::int64_t b = cell_start_[row + w0], e = cell_start_[row + cells_[0]];
        if (b < e) visit(b, e);
        b = cell_start_[row];
        e = cell_start_[row + w1 + 1];
        if (b < e) visit(b, e);
      }
    }
  }
}

void SphDemCoupling::reset_solid_fraction(std::size_t count) {
  if (phi_.size() != count) {
    phi_.assign(count, 0.0);
  } else {
    for (std::size_t i : touched_) phi_[i] = 0.0;  // only entries the last step set
  }
}

// All liquid-sphere pairs within 2h, grouped by liquid particle in ascending order (static schedule:
// thread t owns the t-th contiguous block, so concatenating in thread order keeps the order), then
// transposed by sphere. Both orders are independent of the thread count, so results are reproducible.
void SphDemCoupling::find_pairs(const ParticleArrays& p) {
  touched_.clear();
  touched_start_.assign(1, 0);
  pair_liquid_.clear();
  pair_sphere_.clear();
  pair_w_.clear();
  pair_f_.clear();
  pair_ma_.clear();
  pair_mb_.clear();
  const std::size_t ns = radius_.size();
  sphere_start_.assign(ns + 1, 0);
  sphere_pair_.clear();
  pairs_for_count_ = p.count;
  pairs_valid_ = true;
  if (ns == 0 || p.count == 0) return;

  const std::size_t n = p.count;
  const double* x = p.position.data();
  const bool any_periodic = domain_.any_periodic();
  const bool finite_volume = params_.sphere_model == SphereModel::finite_volume;
  thread_.resize(std::max(1, omp_get_max_threads()));
  for (auto& t : thread_) {
    t.liquid_count.clear();
    t.liquid.clear();
    t.sphere.clear();
    t.w.clear();
    t.f.clear();
    t.ma.clear();
    t.mb.clear();
  }
  std::vector<std::size_t> touched_base, pair_base;
#pragma omp parallel if (n > 2048)
  {
    const int tid = omp_get_thread_num(), nt = omp_get_num_threads();
    ThreadPairs& buf = thread_[tid];
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < n; ++i) {
      if (!p.is_fluid(i)) continue;
      const double* xi = x + 3 * i;
      std::int32_t found = 0;
      for_each_candidate(xi, [&](std::int64_t begin, std::int64_t end) {
        for (std::int64_t slot = begin; slot < end; ++slot) {
          const double* Xs = &sorted_position_[3 * slot];
          double d0 = xi[0] - Xs[0], d1 = xi[1] - Xs[1], d2 = xi[2] - Xs[2];
          if (any_periodic) {
            d0 = domain_.separation(0, d0);
            d1 = domain_.separation(1, d1);
            d2 = domain_.separation(2, d2);
          }
          const double r2 = d0 * d0 + d1 * d1 + d2 * d2;
          if (r2 >= support2_) continue;
          const std::int32_t s = cell_sphere_[slot];
          const double r = std::sqrt(r2);
          if (finite_volume) {
            const SphereVolumeKernel& kernel = volume_kernels_[kernel_of_[s]];
            if (!(r < kernel.support())) continue;
            const SphereVolumeKernel::Values v = kernel.at(r);
            buf.w.push_back(v.fraction);
            buf.f.push_back(v.gradient_over_r);
            buf.ma.push_back(v.moment_a);
            buf.mb.push_back(v.moment_b);
          } else {
            const double Rs = radius_[s], V = (4.0 / 3.0) * M_PI * Rs * Rs * Rs;
            buf.w.push_back(V * kernel_.value(r));
            // (dW/dr)/r -> -3 A/h^2 as r -> 0; it multiplies x_is = 0 there, any finite value will do.
            buf.f.push_back(V * (r > 0.0 ? kernel_.derivative_over_r(r) : -3.0 * kernel_.grad_norm * kernel_.inv_h));
          }
          buf.sphere.push_back(s);
          ++found;
        }
      });
      if (found) {
        buf.liquid.push_back(i);
        buf.liquid_count.push_back(found);
      }
    }
#pragma omp barrier
#pragma omp single
    {
      touched_base.assign(nt + 1, 0);
      pair_base.assign(nt + 1, 0);
      for (int t = 0; t < nt; ++t) {
        touched_base[t + 1] = touched_base[t] + thread_[t].liquid.size();
        pair_base[t + 1] = pair_base[t] + thread_[t].sphere.size();
      }
      touched_.resize(touched_base[nt]);
      touched_start_.resize(touched_base[nt] + 1);
      touched_start_[touched_base[nt]] = std::int64_t(pair_base[nt]);
      pair_liquid_.resize(pair_base[nt]);
      pair_sphere_.resize(pair_base[nt]);
      pair_w_.resize(pair_base[nt]);
      pair_f_.resize(pair_base[nt]);
      pair_ma_.resize(finite_volume ? pair_base[nt] : 0);
      pair_mb_.resize(finite_volume ? pair_base[nt] : 0);
    }
    std::size_t k = pair_base[tid];
    for (std::size_t j = 0; j < buf.liquid.size(); ++j) {
      const std::size_t t = touched_base[tid] + j;
      touched_[t] = buf.liquid[j];
      touched_start_[t] = std::int64_t(k);
      for (std::int32_t c = 0; c < buf.liquid_count[j]; ++c) pair_liquid_[k++] = buf.liquid[j];
    }
    std::copy(buf.sphere.begin(), buf.sphere.end(), pair_sphere_.begin() + pair_base[tid]);
    std::copy(buf.w.begin(), buf.w.end(), pair_w_.begin() + pair_base[tid]);
    std::copy(buf.f.begin(), buf.f.end(), pair_f_.begin() + pair_base[tid]);
    if (finite_volume) {
      std::copy(buf.ma.begin(), buf.ma.end(), pair_ma_.begin() + pair_base[tid]);
      std::copy(buf.mb.begin(), buf.mb.end(), pair_mb_.begin() + pair_base[tid]);
    }
  }

  const std::size_t np = pair_sphere_.size();
  for (std::size_t k = 0; k < np; ++k) ++sphere_start_[pair_sphere_[k] + 1];
  for (std::size_t s = 0; s < ns; ++s) sphere_start_[s + 1] += sphere_start_[s];
  sphere_pair_.resize(np);
  std::vector<std::int64_t> cursor(sphere_start_.begin(), sphere_start_.end() - 1);
  for (std::size_t k = 0; k < np; ++k) sphere_pair_[cursor[pair_sphere_[k]]++] = std::int64_t(k);
}

// P_s and, for finite_volume, G_s: the liquid's pressure continued into the sphere. point: the Shepard
// average sum_i P_i W_is / sum_i W_is (G_s = 0). finite_volume: the linear fit P_i ~ P_s + G_s . d_is,
// least squares weighted by (m_i / rho_i) B_is, exact for a hydrostatic (linear) field whatever the
// particle arrangement, one-sided liquid included; where the fit is singular (a few neighbours in a
// plane) the Shepard average with G_s = 0. rho_s = inverse Tait of P_s.
void SphDemCoupling::fit_sphere_pressures(const ParticleArrays& p) {
  const std::size_t ns = radius_.size();
  const bool finite_volume = params_.sphere_model == SphereModel::finite_volume;
  const double* x = p.position.data();
#pragma omp parallel for schedule(static) if (pair_sphere_.size() > 4096)
  for (std::size_t s = 0; s < ns; ++s) {
    double sum_w = 0.0, sum_pw = 0.0;
    Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
    Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
    const double scale = finite_volume ? 1.0 / volume_kernels_[kernel_of_[s]].support() : 0.0;
    for (std::int64_t q = sphere_start_[s]; q < sphere_start_[s + 1]; ++q) {
      const std::int64_t k = sphere_pair_[q];
      const std::size_t i = pair_liquid_[k];
      const double P = p.pressure[i];
      sum_w += pair_w_[k];
      sum_pw += pair_w_[k] * P;
      if (!finite_volume) continue;
      const double w = p.mass[i] / p.density[i] * pair_w_[k];
      Eigen::Vector4d e;
      e[0] = 1.0;
      for (int a = 0; a < 3; ++a) e[a + 1] = domain_.separation(a, x[3 * i + a] - position_[3 * s + a]) * scale;
      normal.noalias() += w * e * e.transpose();
      rhs += (w * P) * e;
    }
    double ps = sum_w > 0.0 ? sum_pw / sum_w : 0.0;
    double g[3] = {0, 0, 0};
    if (finite_volume && normal(0, 0) > 0.0) {
      const Eigen::LDLT<Eigen::Matrix4d> ldlt(normal);
      const Eigen::Vector4d D = ldlt.vectorD();
      if (ldlt.info() == Eigen::Success && D.minCoeff() > 1e-8 * D.maxCoeff()) {
        const Eigen::Vector4d c = ldlt.solve(rhs);
        ps = c[0];
        for (int a = 0; a < 3; ++a) g[a] = c[a + 1] * scale;
      }
    }
    if (params_.clamp_negative_pressure) ps = std::max(ps, 0.0);
    sphere_pressure_[s] = ps;
    sphere_density_[s] = sum_w > 0.0 ? eos_.density(ps) : params_.liquid_rest_density;  // the core's inverse Tait
    for (int a = 0; a < 3; ++a) sphere_gradient_[3 * s + a] = g[a];
  }
}

// finite_volume, after the pressure pairs: the sphere keeps only the part of its pressure force that a
// non-uniform pressure makes. The symmetric pair form (P_i/rho_i^2 + P_s/rho_s^2) grad B is what keeps
// the liquid out of the ball, but summed over a discrete liquid its uniform part,
//   F_uniform = sum_i m_i rho_l0 P_s (1/rho_i^2 + 1/rho_s^2) grad_i B_is,
// vanishes only if the liquid sits isotropically around the sphere; P_s ~ rho g depth is large against
// rho g R, so a slight anisotropy of the liquid next to the ball gave a force of several % of rho g V that
// grew with depth (measured: -7.5 % of the buoyancy at R = dx, 0.15 m deep; zero in the continuum). The
// sphere's force is therefore the pair sum minus F_uniform (a constant pressure then exerts exactly no
// force), and F_uniform goes back to the liquid neighbours in proportion to m_i B_is, so the liquid's
// local balance is disturbed by a tiny uniform acceleration and liquid + spheres still conserve momentum
// exactly.
void SphDemCoupling::balance_uniform_pressure(const ParticleArrays& p, double* acc) {
  const std::size_t ns = radius_.size();
  const double* x = p.position.data();
  const double rho0 = params_.liquid_rest_density;
  std::vector<double> per_mass(3 * ns, 0.0);  // F_uniform / sum_i m_i B_is [N/kg]
#pragma omp parallel for schedule(static) if (pair_sphere_.size() > 4096)
  for (std::size_t s = 0; s < ns; ++s) {
    const double ps = sphere_pressure_[s], rs = sphere_density_[s];
    double f[3] = {0, 0, 0}, mass_weight = 0.0;
    for (std::int64_t q = sphere_start_[s]; q < sphere_start_[s + 1]; ++q) {
      const std::int64_t k = sphere_pair_[q];
      const std::size_t i = pair_liquid_[k];
      const double rho_i = p.density[i];
      // the sphere's side of the uniform part: -m_i x (its contribution to a_i)
      const double c = p.mass[i] * rho0 * ps * (1.0 / (rho_i * rho_i) + 1.0 / (rs * rs)) * pair_f_[k];
      for (int a = 0; a < 3; ++a) f[a] += c * domain_.separation(a, x[3 * i + a] - position_[3 * s + a]);
      mass_weight += p.mass[i] * pair_w_[k];
    }
    if (mass_weight > 0.0)
      for (int a = 0; a < 3; ++a) per_mass[3 * s + a] = f[a] / mass_weight;
  }
  const std::size_t nt = touched_.size();
#pragma omp parallel for schedule(static) if (nt > 512)
  for (std::size_t t = 0; t < nt; ++t) {
    const std::size_t i = touched_[t];
    const double mi = p.mass[i];
    for (std::int64_t k = touched_start_[t]; k < touched_start_[t + 1]; ++k) {
      const double* g = &per_mass[3 * pair_sphere_[k]];
      const double w = pair_w_[k];
      double* fk = &pair_force_[3 * k];
      for (int a = 0; a < 3; ++a) {
        acc[3 * i + a] += w * g[a];
        fk[a] -= mi * w * g[a];
      }
    }
  }
}

// Phi_i: finite_volume, sum_s B_is, the share of particle i's kernel volume the spheres fill: the solid
// fraction itself, whatever the amount of liquid around (for a liquid that fills the pores it equals
// eq 20's solid part / (liquid part + solid part); in a partly wetted bed, where a few liquid particles
// sit in pores that are mostly empty, eq 20 tends to 1 as the liquid thins, and the Kozeny-Carman drag with
// it to infinity). point: eq 20.
void SphDemCoupling::add_density(const ParticleArrays& p, double* density) {
  reset_solid_fraction(p.count);
  find_pairs(p);
  const bool finite_volume = params_.sphere_model == SphereModel::finite_volume;
  const std::size_t nt = touched_.size();
  const double rho0 = params_.liquid_rest_density;
#pragma omp parallel for schedule(static) if (nt > 1024)
  for (std::size_t t = 0; t < nt; ++t) {
    const std::size_t i = touched_[t];
    double filled = 0.0;  // sum_s B_is (point: sum_s V_s W_is)
    for (std::int64_t k = touched_start_[t]; k < touched_start_[t + 1]; ++k) filled += pair_w_[k];
    const double solid = rho0 * filled;
    phi_[i] = finite_volume ? std::min(filled, max_solid_fraction)
                            : coupling::solid_fraction(density[i], solid);  // eq 20: liquid part = the core's summation
    density[i] += solid;                                    // eq 15 (finite_volume: rho_l0 B)
  }
}

void SphDemCoupling::add_shifting_sums(const ParticleArrays& p, double* sums) {
  // Called by the core right after add_acceleration, at the same positions, so its pairs still hold.
  if (!shifting_pairs_current_ || pairs_for_count_ != p.count) return;
  const std::size_t nt = touched_.size();
  const double* x = p.position.data();
#pragma omp parallel for schedule(static) if (nt > 1024)
  for (std::size_t t = 0; t < nt; ++t) {
    const std::size_t i = touched_[t];
    double* out = sums + 4 * i;
    for (std::int64_t k = touched_start_[t]; k < touched_start_[t + 1]; ++k) {
      const std::int32_t s = pair_sphere_[k];
      for (int a = 0; a < 3; ++a) out[a] += pair_f_[k] * domain_.separation(a, x[3 * i + a] - position_[3 * s + a]);
      out[3] += 3.0 * pair_w_[k];
    }
  }
}

void SphDemCoupling::add_acceleration(const ParticleArrays& p, const double* uvis, double* acc) {
  const std::size_t ns = radius_.size();
  std::fill(force_.begin(), force_.end(), 0.0);
  stable_dt_ = explicit_drag_limit_ = std::numeric_limits<double>::infinity();
  if (ns == 0) return;
  if (!pairs_valid_ || pairs_for_count_ != p.count) {
    // Called without add_density at these positions (spheres reset in between): find the pairs again.
    // The density already holds the solid part, so Phi = solid part / density (eq 20).
    reset_solid_fraction(p.count);
    find_pairs(p);
    const std::size_t nt = touched_.size();
#pragma omp parallel for schedule(static) if (nt > 1024)
    for (std::size_t t = 0; t < nt; ++t) {
      double filled = 0.0;
      for (std::int64_t k = touched_start_[t]; k < touched_start_[t + 1]; ++k) filled += pair_w_[k];
      const double solid = params_.liquid_rest_density * filled;
      const std::size_t i = touched_[t];
      phi_[i] = params_.sphere_model == SphereModel::finite_volume ? std::min(filled, max_solid_fraction)
                                                                   : coupling::solid_fraction(p.density[i] - solid, solid);
    }
  }

  fit_sphere_pressures(p);
  std::vector<double> p_over_rho2(ns, 0.0);
  for (std::size_t s = 0; s < ns; ++s)
    p_over_rho2[s] = sphere_pressure_[s] / (sphere_density_[s] * sphere_density_[s]);

  // Liquid side, in four passes: (0) per sphere, the default law's drag coefficient from the solid
  // fraction around it; (1) every pair's pressure acceleration and drag rate gamma [1/s]; (2) per sphere,
  // K = sum m_i gamma and its relaxation factor; (3) the drag with the factored rates. Each pair's force
  // on the sphere is minus m_i times its contribution to a_i, summed per sphere at the end.
  const std::size_t nt = touched_.size(), np = pair_sphere_.size();
  pair_force_.resize(3 * np);
  pair_gamma_.assign(np, 0.0);
  const double h = params_.smoothing_length, eta2 = 0.01 * h * h;
  const double nu = params_.kinematic_viscosity, kv = params_.viscous_multiplier;
  const double C = params_.darcy_constant, ckc = params_.kozeny_carman_multiplier;
  const bool paper_law = params_.drag_law == DragLaw::paper;
  const bool finite_volume = params_.sphere_model == SphereModel::finite_volume;
  const double* x = p.position.data();
  // (0) Default law: Phi_s is the mean of eq 20's Phi_i over the sphere's liquid neighbours, weighted by
  // their share of its kernel, (m_i / rho_i) W_is; the sphere's drag coefficient K_s (darcy.hpp) is shared
  // among them by the same weights, normalised by their sum S_s, so that sum_i m_i gamma_is = K_s exactly.
  sphere_phi_.assign(ns, 0.0);
  std::vector<double> share_norm(ns, 0.0);  // K_s / S_s [kg/s]
  if (!paper_law) {
#pragma omp parallel for schedule(static) if (np > 4096)
    for (std::size_t s = 0; s < ns; ++s) {
      double S = 0.0, SP = 0.0;
      for (std::int64_t q = sphere_start_[s]; q < sphere_start_[s + 1]; ++q) {
        const std::int64_t k = sphere_pair_[q];
        const std::size_t i = pair_liquid_[k];
        const double w = p.mass[i] / p.density[i] * pair_w_[k];
        S += w;
        SP += w * phi_[i];
      }
      if (!(S > 0.0)) continue;
      sphere_phi_[s] = SP / S;
      share_norm[s] = sphere_drag_coefficient(params_.liquid_rest_density, nu, radius_[s], sphere_phi_[s], kv, ckc) / S;
    }
  }
#pragma omp parallel for schedule(static) if (nt > 512)
  for (std::size_t t = 0; t < nt; ++t) {
    const std::size_t i = touched_[t];
    const double rho_i = p.density[i], mi = p.mass[i];
    const double pi_over_rho2 = p.pressure[i] / (rho_i * rho_i);
    const double phi = phi_[i];
    const double* xi = x + 3 * i;
    double sum_a[3] = {0, 0, 0};
    for (std::int64_t k = touched_start_[t]; k < touched_start_[t + 1]; ++k) {
      const std::int32_t s = pair_sphere_[k];
      const double F = pair_f_[k], ms = params_.liquid_rest_density;  // ms F = m_s (dW/dr)/r (point) or rho_l0 (dB/dr)/r
      double d[3], r2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        d[a] = domain_.separation(a, xi[a] - position_[3 * s + a]);
        r2 += d[a] * d[a];
      }
      const double cp = ms * pair_terms::pressure(pi_over_rho2, p_over_rho2[s], F);
      // finite_volume: the slope of the pressure inside the ball, -(1/rho_l0) T(d) G_s (sphere_volume_kernel.hpp)
      double slope[3] = {0, 0, 0};
      if (finite_volume) {
        const double* G = &sphere_gradient_[3 * s];
        const double dG = d[0] * G[0] + d[1] * G[1] + d[2] * G[2];
        for (int a = 0; a < 3; ++a) slope[a] = -(pair_ma_[k] * G[a] + pair_mb_[k] * d[a] * dG) / ms;
      }
      // cv < 0 in the paper law (x . grad W < 0): a drag towards the sphere's velocity.
      pair_gamma_[k] = paper_law ? -kv * darcy_lambda(phi, C, radius_[s]) * ms *
                                       pair_terms::laminar_viscosity(nu, r2, F, 1.0 / (rho_i + sphere_density_[s]),
                                                                1.0 / (r2 + eta2))
                                 : share_norm[s] * pair_w_[k] / rho_i;  // K_s (m_i W_is / rho_i) / (S_s m_i)
      double* fk = &pair_force_[3 * k];
      for (int a = 0; a < 3; ++a) {
        const double ak = cp * d[a] + slope[a];
        sum_a[a] += ak;
        fk[a] = -mi * ak;
      }
    }
    for (int a = 0; a < 3; ++a) acc[3 * i + a] += sum_a[a];
  }

  if (finite_volume) balance_uniform_pressure(p, acc);

  // K of each sphere, and the factor that makes the DEM's explicit step an exact exponential relaxation;
  // then the share (1 - phi)(F_p + F_other) / K of the other forces that goes through the drag to the liquid.
  const bool relax = dem_dt_ > 0.0 && dem_mass_.size() == ns;
  const bool has_other = other_force_.size() == 3 * ns;
  transfer_.assign(relax ? 3 * ns : 0, 0.0);
#pragma omp parallel for schedule(static) if (np > 4096)
  for (std::size_t s = 0; s < ns; ++s) {
    double K = 0.0;
    for (std::int64_t q = sphere_start_[s]; q < sphere_start_[s + 1]; ++q) {
      const std::int64_t k = sphere_pair_[q];
      K += p.mass[pair_liquid_[k]] * pair_gamma_[k];
    }
    const double M = relax ? dem_mass_[s] : 0.0;
    const double factor = (M > 0.0 && std::isfinite(M)) ? relaxation_factor(K * dem_dt_ / M) : 1.0;
    sphere_relaxation_[s] = factor;
    sphere_drag_[s] = factor * K;
    if (relax && K > 0.0 && factor < 1.0) {
      // The forces besides the drag: the DEM's (F_other) and the liquid's pressure force of pass (1).
      double f[3] = {0, 0, 0};
      for (std::int64_t q = sphere_start_[s]; q < sphere_start_[s + 1]; ++q)
        for (int a = 0; a < 3; ++a) f[a] += pair_force_[3 * sphere_pair_[q] + a];
      for (int a = 0; a < 3; ++a)
        transfer_[3 * s + a] = (1.0 - factor) * (f[a] + (has_other ? other_force_[3 * s + a] : 0.0)) / K;
    }
  }

  double max_beta = 0.0;
#pragma omp parallel for schedule(static) reduction(max : max_beta) if (nt > 512)
  for (std::size_t t = 0; t < nt; ++t) {
    const std::size_t i = touched_[t];
    const double mi = p.mass[i];
    const double* ui = uvis + 3 * i;
    double sum_a[3] = {0, 0, 0}, beta = 0.0;
    for (std::int64_t k = touched_start_[t]; k < touched_start_[t + 1]; ++k) {
      const std::int32_t s = pair_sphere_[k];
      const double g_raw = pair_gamma_[k];
      const double g = pair_gamma_[k] = g_raw * sphere_relaxation_[s];
      beta += g;
      double* fk = &pair_force_[3 * k];
      if (relax) {  // explicit also with the implicit drag: it does not depend on the velocities
        for (int a = 0; a < 3; ++a) {
          const double ak = g_raw * transfer_[3 * s + a];
          sum_a[a] += ak;
          fk[a] -= mi * ak;
        }
      }
      if (implicit_drag_) continue;  // the solve applies the drag; finish_implicit_drag books its reaction
      for (int a = 0; a < 3; ++a) {
        const double ak = -g * (ui[a] - velocity_[3 * s + a]);
        sum_a[a] += ak;
        fk[a] -= mi * ak;
      }
    }
    for (int a = 0; a < 3; ++a) acc[3 * i + a] += sum_a[a];
    max_beta = std::max(max_beta, beta);
  }

#pragma omp parallel for schedule(static) if (np > 4096)
  for (std::size_t s = 0; s < ns; ++s) {
    double f[3] = {0, 0, 0};
    for (std::int64_t q = sphere_start_[s]; q < sphere_start_[s + 1]; ++q) {
      const double* fk = &pair_force_[3 * sphere_pair_[q]];
      for (int a = 0; a < 3; ++a) f[a] += fk[a];
    }
    for (int a = 0; a < 3; ++a) force_[3 * s + a] = f[a];
  }
  const double inf = std::numeric_limits<double>::infinity();
  explicit_drag_limit_ = max_beta > 0.0 ? 0.5 / max_beta : inf;
  stable_dt_ = implicit_drag_ ? inf : explicit_drag_limit_;
  pairs_valid_ = false;  // the next call at other positions must not reuse these pairs
  shifting_pairs_current_ = true;  // but add_shifting_sums, at these same positions, may
}

void SphDemCoupling::add_implicit_drag(const ParticleArrays& p, double* rate, double* target) const {
  if (!implicit_drag_ || pair_gamma_.size() != pair_sphere_.size()) return;
  const std::size_t nt = touched_.size();
#pragma omp parallel for schedule(static) if (nt > 512)
  for (std::size_t t = 0; t < nt; ++t) {
    const std::size_t i = touched_[t];
    if (!p.is_fluid(i)) continue;
    for (std::int64_t k = touched_start_[t]; k < touched_start_[t + 1]; ++k) {
      const double g = pair_gamma_[k];
      const std::int32_t s = pair_sphere_[k];
      rate[i] += g;
      for (int a = 0; a < 3; ++a) target[3 * i + a] += g * velocity_[3 * s + a];
    }
  }
}

void SphDemCoupling::finish_implicit_drag(const ParticleArrays& p, const double* v) {
  if (!implicit_drag_ || pair_gamma_.size() != pair_sphere_.size()) return;
  const std::size_t ns = radius_.size();
  // The liquid lost m_i gamma (v_i' - U_s) dt to each pair (backward Euler): the sphere gains the same,
  // applied by the DEM as this force over its step.
#pragma omp parallel for schedule(static) if (pair_sphere_.size() > 4096)
  for (std::size_t s = 0; s < ns; ++s) {
    for (std::int64_t q = sphere_start_[s]; q < sphere_start_[s + 1]; ++q) {
      const std::int64_t k = sphere_pair_[q];
      const std::size_t i = pair_liquid_[k];
      const double c = p.mass[i] * pair_gamma_[k];
      for (int a = 0; a < 3; ++a) force_[3 * s + a] += c * (v[3 * i + a] - velocity_[3 * s + a]);
    }
  }
}

}  // namespace sphdem::coupling
