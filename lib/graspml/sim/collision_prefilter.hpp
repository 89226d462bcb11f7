#pragma once
/// An exact separation test in front of MuJoCo 2.2's general convex collider
/// for sphere–cylinder pairs, the pair every taxel (a sphere) forms with a
/// cylinder or bottle. MuJoCo's mid phase keeps a pair when the geoms'
/// bounding spheres overlap, and a cylinder's bounding sphere encloses most of
/// both pads, so without this every taxel went through libccd's MPR on every
/// step although only the few touching the object have a contact: that was
/// two thirds of a cylinder grasp's collision time (docs/record.md,
/// benchmark). Pairs the test cannot rule out go to MuJoCo's own function
/// unchanged, and those it rules out are farther apart than the collision
/// margin, where MPR finds no contact either, so the contacts are the same
/// bits (tests SimPrefilter.*).

namespace graspml::sim {

/// True when a sphere (centre `c`, radius `r`) lies farther than `margin`
/// (plus a tolerance far above MPR's) from a cylinder with centre `p`, 3×3
/// row-major orientation `R` (axis = third column), `radius` and
/// `half_height`; false when it touches or may touch.
bool sphere_cylinder_separated(const double c[3], double r, const double p[3], const double R[9], double radius,
                               double half_height, double margin);

/// Puts the test in front of MuJoCo's sphere–cylinder collision function
/// (process-wide: mjCOLLISIONFUNC is one table), or takes it away again.
/// Idempotent; call before any model steps in another thread.
void set_collision_prefilter(bool enabled);
bool collision_prefilter_enabled();

}  // namespace graspml::sim
