// Per-frame scratch vectors that stop allocating once warm. std::vector::assign reallocates to
// exactly the new size whenever it exceeds the capacity, so a buffer sized by a per-frame count
// (segments, regions) would allocate again each time that count reaches a new maximum; these grow
// the capacity geometrically instead, as push_back does.
#pragma once

#include <algorithm>
#include <cstddef>
#include <iterator>

namespace segcat::detail {

template <class Vector>
void reserveGrowing(Vector& v, std::size_t n) {
  if (n > v.capacity()) v.reserve(std::max(n, 2 * v.capacity()));
}

// v.assign(n, value) with geometric capacity growth.
template <class Vector>
void assignGrowing(Vector& v, std::size_t n, const typename Vector::value_type& value) {
  reserveGrowing(v, n);
  v.assign(n, value);
}

// v.assign(first, last) with geometric capacity growth.
template <class Vector, class Iterator>
void assignGrowing(Vector& v, Iterator first, Iterator last) {
  reserveGrowing(v, static_cast<std::size_t>(std::distance(first, last)));
  v.assign(first, last);
}

}  // namespace segcat::detail
