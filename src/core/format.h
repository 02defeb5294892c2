#pragma once
/// Number formatting for printed figures: format_significant (public, include/clrt/files.h).
#include <clrt/files.h>
