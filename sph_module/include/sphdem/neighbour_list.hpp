// Verlet neighbour list built from a linked-cell grid: cost linear in N. Cells are at least
// (support radius + skin) wide; the list is reused until some particle has moved more than skin/2.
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

  // Neighbours j of particle i are indices[offsets[i] .. offsets[i+1]). Full list: (i, j) and (j, i)
  // both appear. Boundary particles only list fluid neighbours (boundary-boundary pairs never act).
  const std::vector<std::int64_t>& offsets() const { return offsets_; }
  const std::vector<std::int32_t>& indices() const { return indices_; }
  double cutoff() const { return cutoff_; }
  long builds() const { return builds_; }
  double mean_neighbours() const;

 private:
  void build(const ParticleArrays& particles, const Domain& domain);
  double cutoff_;  // support radius + skin
  double skin_;
  std::vector<double> reference_position_;
  std::vector<std::int64_t> offsets_;
  std::vector<std::int32_t> indices_;
  long builds_ = 0;
};

}  // namespace sphdem
