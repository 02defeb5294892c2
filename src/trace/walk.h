#pragma once
/// Which walk a batch of rays gets: single rays, or packets of RT_PKW consecutive rays
/// (kernels/rt_trace_packet.h), on the host tracer and on OpenCL CPU devices.
#include <clrt/types.h>

#include <string>

#include "tracer.h"

namespace clrt {

/// Of up to `samples` groups of RT_PKW consecutive rays spread over the batch, the fraction
/// that is coherent: every valid ray of the group in the direction octant of its first valid
/// ray and within 2 degrees of that ray's direction. sampled: how many groups were looked at.
double coherent_groups(RaySpan rays, size_t samples, size_t& sampled);

/// Whether a batch walks as packets under `mode`, and why, in `walk`: "packets of 8
/// (coherent: 97% of 256 sampled groups)", "single rays (packets off)". `unsupported`: why
/// this tracer cannot walk packets for the batch (nullptr when it can).
bool choose_packets(Packets mode, RaySpan rays, const char* unsupported, std::string& walk);

}  // namespace clrt
