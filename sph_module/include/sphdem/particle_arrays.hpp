// Particle data as a structure of arrays: one contiguous array per field, vectors stored xyz-interleaved.
// The arrays are sized once at construction and never reallocated, so numpy views stay valid.
#pragma once
#include <cstdint>
#include <vector>

namespace sphdem {

enum class ParticleKind : std::uint8_t {
  fluid = 0,     // integrated liquid particle
  boundary = 1,  // dummy wall particle: counted in density, pressure extrapolated (Adami et al. 2012),
                 // moved kinematically with its prescribed velocity
  sliding_boundary = 2,  // dummy particle of a wall that slides along itself (a plane with a tangential
                         // velocity, a lid): its velocity is the wall's surface velocity for the no-slip
                         // terms, but it stays in place, as the surface it stands for does
};

struct ParticleArrays {
  std::size_t count = 0;
  std::vector<double> position;      // [m], 3 per particle
  std::vector<double> velocity;      // [m/s], 3 per particle (boundary: prescribed wall velocity)
  std::vector<double> acceleration;  // [m/s^2], 3 per particle
  std::vector<double> mass;          // [kg]
  std::vector<double> density;       // [kg/m^3]
  std::vector<double> pressure;      // [Pa]
  std::vector<std::uint8_t> kind;    // ParticleKind
  std::vector<std::int64_t> id;      // stable identity for output

  explicit ParticleArrays(std::size_t n = 0) { resize(n); }

  void resize(std::size_t n) {
    count = n;
    position.assign(3 * n, 0.0);
    velocity.assign(3 * n, 0.0);
    acceleration.assign(3 * n, 0.0);
    mass.assign(n, 0.0);
    density.assign(n, 0.0);
    pressure.assign(n, 0.0);
    kind.assign(n, 0);
    id.assign(n, 0);
  }

  bool is_fluid(std::size_t i) const { return kind[i] == static_cast<std::uint8_t>(ParticleKind::fluid); }
  bool moves_with_its_velocity(std::size_t i) const {
    return kind[i] != static_cast<std::uint8_t>(ParticleKind::sliding_boundary);
  }
};

}  // namespace sphdem
