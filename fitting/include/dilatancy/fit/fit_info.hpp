#pragma once
/// What the fitting component can do in this build, so the tool can say so honestly.
#include <string_view>

namespace dilatancy::fit {

/// One line stating the component's state; reduction arrives with issue 6, fits with issue 7.
std::string_view capability_summary() noexcept;

}  // namespace dilatancy::fit
