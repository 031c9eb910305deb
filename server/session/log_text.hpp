// Text from outside (vehicle and server ids, profile names, errors quoting
// them) made safe for one log line, so no client can forge or break lines.
#pragma once

#include <string>
#include <string_view>

namespace terraloc::service {

/// `s` with every byte outside printable ASCII, and the backslash, escaped:
/// \n \r \t for those three, \xNN for the others ("a\nb" -> "a\\nb").
/// Unambiguous: the escaped text never holds a control character, and
/// distinct inputs give distinct outputs.
std::string printable(std::string_view s);

/// True when `s` holds a control character (a byte below 0x20, or 0x7f).
bool has_control_char(std::string_view s);

}  // namespace terraloc::service
