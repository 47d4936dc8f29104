#pragma once
// One field list per config struct (the model is Drake's `Serialize(Archive*)`): a struct names each
// of its fields once, with the bound the loader enforces,
//
//   template <class A> void Serialize(A* a) {
//     a->Visit(MRTB_NVP(turn_cost));
//     a->Visit(MRTB_NVP(min_step_cost), Bound::above(0));
//   }
//
// and every archive walks that list: the strict YAML loader (unknown keys, types, bounds), the dumper
// (every default written) and the key lister (mrtb/description/archive.hpp). A closed set of names is
// an enum with a `names_of(E)` function found by argument-dependent lookup, listing each value's name.
#include <limits>
#include <span>
#include <type_traits>
#include <utility>

namespace mrtb {

template <class T>
struct NameValue {
  const char* name;
  T* value;
};
#define MRTB_NVP(field) \
  ::mrtb::NameValue<std::remove_reference_t<decltype(field)>> { #field, &(field) }

// The values a numeric field (or each element of a list of numbers) may take.
struct Bound {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;   // lo itself excluded
  bool interval = false;  // a value outside is refused as "must be in [lo, hi]" (else the bound it broke)
  static Bound at_least(double lo) { return {lo, std::numeric_limits<double>::infinity(), false}; }
  static Bound above(double lo) { return {lo, std::numeric_limits<double>::infinity(), true}; }
  static Bound range(double lo, double hi) { return {lo, hi, false}; }
  static Bound interval_of(double lo, double hi) { return {lo, hi, false, true}; }  // e.g. a probability
  static Bound probability() { return interval_of(0, 1); }
};

// The value <-> name table of an enum, as `names_of` returns it (a static array).
template <class E>
using EnumNames = std::span<const std::pair<E, const char*>>;

}  // namespace mrtb
