#include "dilatancy/engine/engine_info.hpp"

namespace dilatancy::engine {

std::string_view capability_summary() noexcept {
  return "the disk simulation is not built yet (planned: issue 3); use dilatancy-model";
}

}  // namespace dilatancy::engine
