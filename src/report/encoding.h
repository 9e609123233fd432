// Compact encodings of the data an HTML report carries (see docs/report.md, "Data in the page").
//
// Sample tracks (marker or joint coordinates over frames) are quantised to a fixed step
// (0.1 mm) and stored as zigzag LEB128 varints of their second differences: smooth motion at
// mocap rates gives mostly one byte per coordinate. Masks (valid, changed) are run lengths.
// The page decodes both in JavaScript (web/src/data.js); the decoders here serve the tests.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace kinrepair::report {

// Quantisation step of positions in the page, metres.
inline constexpr double kPositionQuantum = 1e-4;

// Run lengths of a 0/1 mask, alternating and starting with a run of 0s (possibly empty):
// {0,0,1,1,1,0} -> [2, 3, 1]; {1,1} -> [0, 2]; {} -> [].
std::vector<int> run_lengths(const std::vector<std::uint8_t>& mask);
// The mask back from its run lengths. Throws kinrepair::Error when they are negative.
std::vector<std::uint8_t> expand_runs(const std::vector<int>& runs);

// Appends `count` values, values[0], values[stride], ..., quantised to round(v / quantum), as
// zigzag varints of their second differences (the sequence starts from two implicit zeros).
// Throws kinrepair::Error for a non-finite value or one beyond +-2^40 quanta.
void append_track(std::string& out, const double* values, std::size_t count, std::size_t stride, double quantum);
// Reads `count` values written by append_track from bytes[offset...], advancing offset; values
// come back as integer multiples of quantum. Throws kinrepair::Error on truncated or bad input.
std::vector<double> read_track(std::string_view bytes, std::size_t& offset, std::size_t count, double quantum);

// Standard base64 (RFC 4648, with padding) and back; decode throws kinrepair::Error on bad input.
std::string base64_encode(std::string_view bytes);
std::string base64_decode(std::string_view text);

}  // namespace kinrepair::report
