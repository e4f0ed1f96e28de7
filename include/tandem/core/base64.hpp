#pragma once
/// @file
/// Base64 (RFC 4648 §4: the standard alphabet, '=' padding, no line breaks), as the model file
/// stores its matrices: little-endian IEEE-754 doubles, base64-encoded (model/bundle.hpp).

#include <string>
#include <vector>

namespace tandem {

/// The base64 text of `bytes` (4 characters per 3 bytes, the last group padded with '=').
std::string to_base64(const std::vector<unsigned char>& bytes);

/// Decodes `text` into `bytes`. False, with `bytes` unspecified, when the length is not a
/// multiple of 4, a character is outside the alphabet, or '=' appears anywhere but in the
/// last group's last two places.
bool from_base64(const std::string& text, std::vector<unsigned char>& bytes);

}  // namespace tandem
