#pragma once
/// The one error type, clrt::Error, is public: include/clrt/types.h.
#include <clrt/types.h>
