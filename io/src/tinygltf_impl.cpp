// tinygltf compiled from Debian's header (README.Debian, second route) for sanitizer builds, so
// that the fuzzer instruments the parser too. Normal builds link Debian's libtinygltf instead.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
