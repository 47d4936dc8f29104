// A visitor made of lambdas, one per alternative of a std::variant:
//   std::visit(mrtb::Overloaded{[](const A&) { ... }, [](const B&) { ... }}, v);
#pragma once

namespace mrtb {

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

}  // namespace mrtb
