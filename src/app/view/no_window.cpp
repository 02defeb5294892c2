// clrt view without GLFW and OpenGL at build time: the command says so (src/app/cmd_view.cpp).
#include <clrt/types.h>

#include "../view.h"

namespace clrt {

bool view_available() { return false; }

void run_view(const ViewOptions&) { throw Error("view", "this clrt was built without GLFW and OpenGL"); }

}  // namespace clrt
