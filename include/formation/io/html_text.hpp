#pragma once
// Text placed in an HTML page: the run report's title and the localization report's labels.

#include <string>
#include <string_view>

namespace formation::io {

/// `text` with &, <, >, " and ' replaced by their character references, so that it reads as itself in an
/// element's text or an attribute's value.
[[nodiscard]] std::string escape_html(std::string_view text);

}  // namespace formation::io
