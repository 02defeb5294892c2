#pragma once
/// Which walk a batch of rays gets: single rays, or packets of consecutive rays
/// (kernels/rt_trace_packet.h), on the host tracer and on OpenCL CPU devices.
#include <clrt/types.h>

#include <string>

#include "tracer.h"

namespace clrt {

/// Of up to `samples` groups of `lanes` consecutive rays spread over the batch, the fraction
/// that is coherent: every valid ray of the group in the direction octant of its first valid
/// ray and within lanes / 4 degrees (2 for 8 lanes, 4 for 16) of that ray's direction. sampled: how many groups were looked at.
double coherent_groups(RaySpan rays, size_t samples, size_t& sampled, size_t lanes);

/// The row width of a batch laid out as image rows (a camera's rays in scan-line order, the
/// ray files clrt rays and bench write): the first place where the step between neighbouring
/// directions jumps (a row's end), checked on rays sampled over the batch (each one's
/// neighbour a row down about as near as its neighbour in the row, and every sampled row
/// ending in a jump). 0 when the batch does not look like rows of 16 rays or more.
size_t image_row_width(RaySpan rays);

/// Whether a batch walks as packets of `lanes` rays under `mode`, and why, in `walk`:
/// "packets of 16 (coherent: 97% of 256 sampled groups)", "single rays (packets off)".
/// `unsupported`: why this tracer cannot walk packets for the batch (nullptr when it can).
bool choose_packets(Packets mode, RaySpan rays, size_t lanes, const char* unsupported, std::string& walk);

}  // namespace clrt
