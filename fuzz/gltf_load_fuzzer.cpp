// libFuzzer target for the glTF loader: any bytes, as .glb and as .gltf, must give an Asset or an
// Error — never a crash, a hang or undefined behaviour. Built by `make fuzz` (clang,
// -fsanitize=fuzzer,address,undefined; tinygltf compiled from its header with the same flags).
#include <algorithm>
#include <cstdint>
#include <string_view>
#include <vector>

#include "untangle/io/gltf.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<uint8_t> bytes(data, data + size);
  // The name decides how the bytes are read; the folder holds no files, so external URIs fail.
  for (const char* name : {"/nonexistent/fuzz.glb", "/nonexistent/fuzz.gltf"}) {
    auto asset = untangle::io::loadMemory(bytes, name);
    if (asset) {
      (void)asset->findAnimation("0");
      // --animation takes any text: the input's first bytes as a name or index.
      (void)asset->findAnimation(std::string_view(reinterpret_cast<const char*>(data), std::min<size_t>(size, 24)));
      (void)asset->character.limbTree();
    }
  }
  return 0;
}
