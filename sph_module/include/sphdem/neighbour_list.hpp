// Verlet neighbour lists built from a linked-cell grid: cost linear in N. Cells are at least
// (support radius + skin) wide; the lists are reused until some particle has moved more than skin/2.
//
// Each liquid particle i owns two slices: liquid partners j > i (a half list: every liquid pair is
// stored once and both sides are updated from it, Newton's third law), then its boundary partners.
// Boundary particles own no entries: every liquid-boundary pair is in its liquid particle's list, and
// the pressure extrapolation scatters from there (dummy_boundary.cpp). Boundary-boundary pairs never act.
#pragma once
#include <cstdint>
#include <vector>

#include "sphdem/domain.hpp"
#include "sphdem/particle_arrays.hpp"

namespace sphdem {

class NeighbourList {
 public:
  NeighbourList(double support_radius, double skin);

  // Rebuilds when needed (or when forced); returns true if it rebuilt.
  bool update(const ParticleArrays& particles, const Domain& domain, bool force = false);
  // True once some particle has moved more than skin/2 since the last build (or never built).
  bool is_stale(const ParticleArrays& particles, const Domain& domain) const;
  void rebuild(const ParticleArrays& particles, const Domain& domain) { build(particles, domain); }
  // Particle indices ordered cell by cell (the order the lists are built in): storing particles in
  // this order keeps neighbours close in memory for the pair loops and the next build.
  std::vector<std::int32_t> spatial_order(const ParticleArrays& particles, const Domain& domain) const;

  // Entries of particle i are indices[offsets[i] .. offsets[i+1]) (none for a boundary particle); the
  // liquid half-list part is [offsets[i], boundary_begin[i]) and the boundary part [boundary_begin[i],
  // offsets[i+1]).
  const std::vector<std::int64_t>& offsets() const { return offsets_; }
  const std::vector<std::int64_t>& boundary_begin() const { return boundary_begin_; }
  const std::vector<std::int32_t>& indices() const { return indices_; }
  double cutoff() const { return cutoff_; }
  long builds() const { return builds_; }
  // Mean number of partners a liquid particle has within the cutoff (both halves counted).
  double mean_neighbours() const { return mean_liquid_neighbours_; }

 private:
  void build(const ParticleArrays& particles, const Domain& domain);
  double cutoff_;  // support radius + skin
  double skin_;
  std::vector<double> reference_position_;
  std::vector<std::int64_t> offsets_, boundary_begin_;
  std::vector<std::int32_t> indices_;
  double mean_liquid_neighbours_ = 0.0;
  long builds_ = 0;
};

}  // namespace sphdem
