#include "sphdem/neighbour_list.hpp"

#include <algorithm>
#include <cmath>

#include "sphdem/cell_grid.hpp"
#include "sphdem/errors.hpp"

#include <omp.h>

namespace sphdem {

NeighbourList::NeighbourList(double support_radius, double skin)
    : cutoff_(support_radius + skin), skin_(skin) {
  require_positive("support_radius", support_radius, "m");
  if (skin < 0.0) throw_parameter("neighbour_skin", skin, "must be >= 0 m");
}

bool NeighbourList::is_stale(const ParticleArrays& p, const Domain& domain) const {
  if (reference_position_.size() != p.position.size()) return true;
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
  return moved;
}

bool NeighbourList::update(const ParticleArrays& p, const Domain& domain, bool force) {
  const bool stale = force || is_stale(p, domain);
  if (stale) build(p, domain);
  return stale;
}

namespace {
// The cell grid of a build: cells at least `cutoff` wide, periodic axes wrapped.
struct CellGrid {
  int cells[3];
  double size[3];
  CellGrid(const Domain& domain, double cutoff) {
    for (int a = 0; a < 3; ++a) {
      const double L = domain.length(a);
      cells[a] = std::max(1, int(std::floor(L / cutoff)));
      if (domain.periodic[a] && cells[a] < 3) {
        // With fewer than 3 cells the minimum image is no longer unique within the cutoff.
        throw_parameter("domain length (periodic axis " + std::to_string(a) + ")", L,
                        "must be >= 3 x (2h + skin) = " + std::to_string(3 * cutoff) + " m");
      }
      size[a] = L / cells[a];
    }
  }
  std::int64_t count() const { return std::int64_t(cells[0]) * cells[1] * cells[2]; }
  int coord(const double* x, const Domain& domain, int a) const {
    int c = int(std::floor((x[a] - domain.lo[a]) / size[a]));
    if (domain.periodic[a]) c = int(cell_grid::wrap(c, cells[a]));
    return std::clamp(c, 0, cells[a] - 1);  // particles just outside a solid box side still bin
  }
  std::int64_t index(const double* x, const Domain& domain) const {
    return cell_grid::flat_index(coord(x, domain, 0), coord(x, domain, 1), coord(x, domain, 2), cells);
  }
};
}  // namespace

std::vector<std::int32_t> NeighbourList::spatial_order(const ParticleArrays& p, const Domain& domain) const {
  const CellGrid grid(domain, cutoff_);
  const std::size_t n = p.count;
  std::vector<std::int64_t> cell(n), start(grid.count() + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = grid.index(&p.position[3 * i], domain);
    ++start[cell[i] + 1];
  }
  for (std::int64_t c = 0; c < grid.count(); ++c) start[c + 1] += start[c];
  std::vector<std::int32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[start[cell[i]]++] = std::int32_t(i);
  return order;
}

void NeighbourList::build(const ParticleArrays& p, const Domain& domain) {
  const std::size_t n = p.count;
  const double* x = p.position.data();
  const CellGrid grid(domain, cutoff_);
  const int* cells = grid.cells;
  const std::int64_t n_cells = grid.count();
  auto cell_coord = [&](std::size_t i, int a) { return grid.coord(&x[3 * i], domain, a); };

  // Counting sort of particles into cells.
  std::vector<std::int64_t> particle_cell(n);
  std::vector<std::int64_t> cell_start(n_cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t c = cell_grid::flat_index(cell_coord(i, 0), cell_coord(i, 1), cell_coord(i, 2), cells);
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
  // Visits every particle within the cutoff of liquid particle i.
  auto for_each_neighbour = [&](std::size_t i, auto&& visit) {
    const int ci[3] = {cell_coord(i, 0), cell_coord(i, 1), cell_coord(i, 2)};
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
          const std::int64_t c = cell_grid::flat_index(cell_grid::wrap(cx, cells[0]), cell_grid::wrap(cy, cells[1]),
                                                       cell_grid::wrap(cz, cells[2]), cells);
          for (std::int64_t k = cell_start[c]; k < cell_start[c + 1]; ++k) {
            const std::int32_t j = cell_particles[k];
            if (std::size_t(j) == i) continue;
            double d2 = 0;
            for (int a = 0; a < 3; ++a) {
              const double d = domain.separation(a, x[3 * i + a] - x[3 * j + a]);
              d2 += d * d;
            }
            if (d2 < cutoff2) visit(j);
          }
        }
  };

  // One scan of the 27 cells per particle. Each thread appends the lists of its contiguous block of
  // particles (static schedule) to its own buffer; the buffers are then joined in thread order.
  offsets_.assign(n + 1, 0);
  boundary_begin_.assign(n, 0);
  std::vector<std::int64_t> half_count(n, 0);
  long liquid_partner_total = 0;
  std::size_t liquid_count = 0;
  const int threads = omp_get_max_threads();
  std::vector<std::vector<std::int32_t>> buffers(threads);
#pragma omp parallel reduction(+ : liquid_count)
  {
    std::vector<std::int32_t>& out = buffers[omp_get_thread_num()];
    std::vector<std::int32_t> walls;
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t before = out.size();
      if (p.is_fluid(i)) {
        walls.clear();
        for_each_neighbour(i, [&](std::int32_t j) {
          if (!p.is_fluid(j)) walls.push_back(j);
          else if (std::size_t(j) > i) out.push_back(j);
        });
        half_count[i] = std::int64_t(out.size() - before);
        out.insert(out.end(), walls.begin(), walls.end());
        ++liquid_count;
      }
      offsets_[i + 1] = std::int64_t(out.size() - before);
    }
  }
  for (std::size_t i = 0; i < n; ++i) offsets_[i + 1] += offsets_[i];
  indices_.clear();
  indices_.reserve(offsets_[n]);
  for (const auto& b : buffers) indices_.insert(indices_.end(), b.begin(), b.end());
  for (std::size_t i = 0; i < n; ++i) boundary_begin_[i] = offsets_[i] + half_count[i];
  // Every liquid pair is stored once but counts for both particles.
  for (std::size_t i = 0; i < n; ++i)
    if (p.is_fluid(i)) liquid_partner_total += 2 * half_count[i] + (offsets_[i + 1] - boundary_begin_[i]);
  mean_liquid_neighbours_ = liquid_count ? double(liquid_partner_total) / double(liquid_count) : 0.0;
  reference_position_ = p.position;
  ++builds_;
}

}  // namespace sphdem
