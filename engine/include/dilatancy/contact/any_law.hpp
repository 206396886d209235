#pragma once
/// The finite set of normal laws, chosen once at the edge of a run (STYLE P2).
#include <cmath>
#include <string>
#include <string_view>
#include <variant>

#include "dilatancy/contact/hertz.hpp"
#include "dilatancy/contact/hooke.hpp"
#include "dilatancy/contact/no_tension.hpp"
#include "dilatancy/core/error.hpp"

namespace dilatancy::contact {

/// Every law a run can use. `std::visit` once per run gives each instantiation its own
/// branch-free inner loop: a Hooke run contains no Hertz code.
using AnyLaw = std::variant<Hooke, Hertz, NoTension<Hooke>, NoTension<Hertz>>;

static_assert(NormalLaw<NoTension<Hooke>> && NormalLaw<NoTension<Hertz>>);

/// Builds the law named `law` ("hooke" or "hertz") with k' and γ', wrapped in NoTension if
/// `clip_attraction` (SPEC §1). Validated once here, so the kernels need not check.
/// Throws core::ConfigError naming the key, the value and what is allowed.
[[nodiscard]] inline AnyLaw make_law(std::string_view law, double k, double gamma,
                                     bool clip_attraction) {
  if (!(std::isfinite(k) && k > 0.0)) {
    throw core::ConfigError("contact.k = " + std::to_string(k) + ": must be finite and > 0");
  }
  if (!(std::isfinite(gamma) && gamma >= 0.0)) {
    throw core::ConfigError("contact.gamma = " + std::to_string(gamma) +
                            ": must be finite and >= 0");
  }
  if (law == "hooke") {
    const Hooke l{k, gamma};
    return clip_attraction ? AnyLaw{NoTension<Hooke>{l}} : AnyLaw{l};
  }
  if (law == "hertz") {
    const Hertz l{k, gamma};
    return clip_attraction ? AnyLaw{NoTension<Hertz>{l}} : AnyLaw{l};
  }
  throw core::ConfigError("contact.law = \"" + std::string(law) +
                          "\": expected \"hooke\" or \"hertz\"");
}

}  // namespace dilatancy::contact
