#include "dilatancy/fit/fit_info.hpp"

namespace dilatancy::fit {

std::string_view capability_summary() noexcept {
  return "reduction and fits are not built yet (planned: issues 6 and 7)";
}

}  // namespace dilatancy::fit
