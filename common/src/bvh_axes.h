// The change of axes between our world and BVH's (docs/conventions.md §8), both ways, for the
// BVH writer (take_bvh.cpp) and reader (bvh_import.cpp). Private to common/.
#pragma once

#include "emotion/quat.h"

namespace emotion::bvh {

// Ours (x forward, y left, z up) to BVH's (x left, y up, z forward): bvh = (our.y, our.z, our.x).
inline Vec3 ToBvh(const Vec3& v) { return {v.y, v.z, v.x}; }
// The same cyclic permutation P applied to a rotation: R_bvh = P R P^T, in quaternion form.
inline Quat ToBvh(const Quat& q) { return Quat(q.w, q.y, q.z, q.x); }

// The inverses: ours = (bvh.z, bvh.x, bvh.y), and a BVH quaternion (w, x, y, z) is ours (w, z, x,
// y).
inline Vec3 FromBvh(const Vec3& v) { return {v.z, v.x, v.y}; }
inline Quat FromBvh(const Quat& q) { return Quat(q.w, q.z, q.x, q.y); }

}  // namespace emotion::bvh
