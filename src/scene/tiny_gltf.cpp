// The one translation unit that compiles TinyGLTF (Debian's libtinygltf-dev ships the
// header-only library). It takes nlohmann/json and stb_image from the packages the project
// already uses; stb_image's code is in Debian's libstb (linked through PkgConfig::STB), so
// only declarations are included. External images are not read by TinyGLTF: clrt resolves
// and checks them itself, as it does OBJ textures, and decodes them when rendering.
// TINYGLTF_NO_STB_IMAGE_WRITE and TINYGLTF_NO_EXTERNAL_IMAGE come from CMakeLists.txt, so
// that gltf.cpp sees the same declarations.
#define TINYGLTF_IMPLEMENTATION
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#endif
#include <tiny_gltf.h>
