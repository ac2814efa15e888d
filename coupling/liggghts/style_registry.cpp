// Modify::fix_map (style name -> creator) is private in LIGGGHTS 3.8, and the Debian library cannot be
// rebuilt. C++ lets an explicit template instantiation name a private member ([temp.explicit]: access
// checking does not apply to the names in an explicit instantiation), so a pointer-to-member obtained
// there reaches the map. This is a documented language rule, not undefined behaviour; it depends only on
// the member's name and type, which the installed header states.
#include "style_registry.hpp"

#include <map>
#include <string>

#include "fix_sphdem_coupling.hpp"
#include "lammps.h"
#include "modify.h"

namespace sphdem::liggghts {
namespace {

using FixCreator = LAMMPS_NS::Fix* (*)(LAMMPS_NS::LAMMPS*, int, char**);
using FixMap = std::map<std::string, FixCreator>;

struct FixMapMember {
  using type = FixMap* LAMMPS_NS::Modify::*;
  friend type member(FixMapMember);
};

template <class Tag, typename Tag::type Pointer>
struct ExposeMember {
  friend typename Tag::type member(Tag) { return Pointer; }
};

template struct ExposeMember<FixMapMember, &LAMMPS_NS::Modify::fix_map>;

LAMMPS_NS::Fix* create_coupling_fix(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg) {
  return new FixSphdemCoupling(lmp, narg, arg);
}

}  // namespace

void register_styles(LAMMPS_NS::LAMMPS* lmp) {
  FixMap& fixes = *(lmp->modify->*member(FixMapMember{}));
  fixes["sphdem/coupling"] = &create_coupling_fix;
}

}  // namespace sphdem::liggghts
