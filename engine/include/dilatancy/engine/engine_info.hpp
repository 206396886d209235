#pragma once
/// What the engine can do in this build, so the tool can say so honestly.
#include <string_view>

namespace dilatancy::engine {

/// One line stating the engine's state; the full simulation arrives with issue 3.
std::string_view capability_summary() noexcept;

}  // namespace dilatancy::engine
