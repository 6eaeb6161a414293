// Writing files the way every untangle output is written: to a temporary file beside the target,
// renamed into place, so a failure leaves no partial file and an existing one unchanged.
#pragma once

#include <filesystem>
#include <string>

#include "untangle/io/result.h"

namespace untangle::io {

Status writeTextFile(const std::filesystem::path& out, const std::string& text);

}  // namespace untangle::io
