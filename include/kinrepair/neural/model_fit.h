// Whether a neural model can be the reference of a subject (`repair --reference neural|auto`).
#pragma once
#include <string>

#include "kinrepair/neural/model.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// The model's markers and joints the subject lacks, in one line ("3 of the model's markers and joints
// are not in the subject (marker LFHD, ...)"), or "" when it fits.
std::string model_misfit(const NeuralModel& model, const Subject& subject);

}  // namespace kinrepair
