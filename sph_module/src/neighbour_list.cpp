#include "sphdem/neighbour_list.hpp"

#include <algorithm>
#include <cmath>

#include "sphdem/errors.hpp"

namespace sphdem {

NeighbourList::NeighbourList(double support_radius, double skin)
    : cutoff_(support_radius + skin), skin_(skin) {
  require_positive("support_radius", support_radius, "m");
  if (skin < 0.0) throw_parameter("neighbour_skin", skin, "must be >= 0 m");
}

bool NeighbourList::update(const ParticleArrays& p, const Domain& domain, bool force) {
  bool stale = force || reference_position_.size() != p.position.size();
  if (!stale) {
    // Rebuild once any particle may have moved a neighbour into the support: |dx| > skin/2.
    const double limit2 = 0.25 * skin_ * skin_;
    const std::size_t n = p.count;
    const double* x = p.position.data();
    const double* x0 = reference_position_.data();
    int moved = 0;
#pragma omp parallel for reduction(| : moved) schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      double d2 = 0;
      for (int a = 0; a < 3; ++a) {
        const double d = domain.separation(a, x[3 * i + a] - x0[3 * i + a]);
        d2 += d * d;
      }
      moved |= (d2 > limit2);
    }
    stale = moved;
  }
  if (stale) build(p, domain);
  return stale;
}

void NeighbourList::build(const ParticleArrays& p, const Domain& domain) {
  const std::size_t n = p.count;
  const double* x = p.position.data();
  int cells[3];
  double cell_size[3];
  for (int a = 0; a < 3; ++a) {
    const double L = domain.length(a);
    cells[a] = std::max(1, int(std::floor(L / cutoff_)));
    if (domain.periodic[a] && cells[a] < 3) {
      // With fewer than 3 cells the minimum image is no longer unique within the cutoff.
      throw_parameter("domain length (periodic axis " + std::to_string(a) + ")", L,
                      "must be >= 3 x (2h + skin) = " + std::to_string(3 * cutoff_) + " m");
    }
    cell_size[a] = L / cells[a];
  }
  const std::int64_t n_cells = std::int64_t(cells[0]) * cells[1] * cells[2];

  auto cell_coord = [&](std::size_t i, int a) {
    int c = int(std::floor((x[3 * i + a] - domain.lo[a]) / cell_size[a]));
    if (domain.periodic[a]) c = ((c % cells[a]) + cells[a]) % cells[a];
    return std::clamp(c, 0, cells[a] - 1);  // particles just outside a solid box side still bin
  };

  // Counting sort of particles into cells.
  std::vector<std::int64_t> particle_cell(n);
  std::vector<std::int64_t> cell_start(n_cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t c =
        (std::int64_t(cell_coord(i, 2)) * cells[1] + cell_coord(i, 1)) * cells[0] + cell_coord(i, 0);
    particle_cell[i] = c;
    ++cell_start[c + 1];
  }
  for (std::int64_t c = 0; c < n_cells; ++c) cell_start[c + 1] += cell_start[c];
  std::vector<std::int32_t> cell_particles(n);
  {
    std::vector<std::int64_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) cell_particles[fill[particle_cell[i]]++] = std::int32_t(i);
  }

  const double cutoff2 = cutoff_ * cutoff_;
  // Visits the partners of i within the cutoff that i stores (see the header): for liquid i, liquid
  // j > i then boundary j; for boundary i, liquid j. Two passes (count, then fill) keep the list
  // compact and let every particle write its own slice without locks.
  enum Part { liquid_half, boundary_partners, all_stored };
  auto for_each_neighbour = [&](std::size_t i, Part part, auto&& visit) {
    const int ci[3] = {cell_coord(i, 0), cell_coord(i, 1), cell_coord(i, 2)};
    const bool i_is_boundary = !p.is_fluid(i);
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = ci[a] - 1;
      hi[a] = ci[a] + 1;
      if (!domain.periodic[a]) {
        lo[a] = std::max(lo[a], 0);
        hi[a] = std::min(hi[a], cells[a] - 1);
      }
    }
    for (int cz = lo[2]; cz <= hi[2]; ++cz)
      for (int cy = lo[1]; cy <= hi[1]; ++cy)
        for (int cx = lo[0]; cx <= hi[0]; ++cx) {
          const int wx = (cx + cells[0]) % cells[0], wy = (cy + cells[1]) % cells[1],
                    wz = (cz + cells[2]) % cells[2];
          const std::int64_t c = (std::int64_t(wz) * cells[1] + wy) * cells[0] + wx;
          for (std::int64_t k = cell_start[c]; k < cell_start[c + 1]; ++k) {
            const std::int32_t j = cell_particles[k];
            if (std::size_t(j) == i) continue;
            const bool j_is_fluid = p.is_fluid(j);
            if (i_is_boundary) {
              if (!j_is_fluid) continue;
            } else if (part == liquid_half) {
              if (!j_is_fluid || std::size_t(j) < i) continue;
            } else if (part == boundary_partners) {
              if (j_is_fluid) continue;
            }
            double d2 = 0;
            for (int a = 0; a < 3; ++a) {
              const double d = domain.separation(a, x[3 * i + a] - x[3 * j + a]);
              d2 += d * d;
            }
            if (d2 < cutoff2) visit(j);
          }
        }
  };

  offsets_.assign(n + 1, 0);
  boundary_begin_.assign(n, 0);
  std::vector<std::int64_t> half_count(n, 0);
  long liquid_partner_total = 0;
  std::size_t liquid_count = 0;
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : liquid_count)
  for (std::size_t i = 0; i < n; ++i) {
    std::int64_t count = 0;
    if (p.is_fluid(i)) {
      for_each_neighbour(i, liquid_half, [&](std::int32_t) { ++count; });
      half_count[i] = count;
      for_each_neighbour(i, boundary_partners, [&](std::int32_t) { ++count; });
      ++liquid_count;
    } else {
      for_each_neighbour(i, all_stored, [&](std::int32_t) { ++count; });
    }
    offsets_[i + 1] = count;
  }
  for (std::size_t i = 0; i < n; ++i) offsets_[i + 1] += offsets_[i];
  indices_.resize(offsets_[n]);
#pragma omp parallel for schedule(dynamic, 256)
  for (std::size_t i = 0; i < n; ++i) {
    std::int64_t k = offsets_[i];
    if (p.is_fluid(i)) {
      for_each_neighbour(i, liquid_half, [&](std::int32_t j) { indices_[k++] = j; });
      boundary_begin_[i] = k;
      for_each_neighbour(i, boundary_partners, [&](std::int32_t j) { indices_[k++] = j; });
    } else {
      boundary_begin_[i] = k;
      for_each_neighbour(i, all_stored, [&](std::int32_t j) { indices_[k++] = j; });
    }
  }
  // Every liquid pair is stored once but counts for both particles.
  for (std::size_t i = 0; i < n; ++i)
    if (p.is_fluid(i)) liquid_partner_total += 2 * half_count[i] + (offsets_[i + 1] - boundary_begin_[i]);
  mean_liquid_neighbours_ = liquid_count ? double(liquid_partner_total) / double(liquid_count) : 0.0;
  reference_position_ = p.position;
  ++builds_;
}

}  // namespace sphdem
