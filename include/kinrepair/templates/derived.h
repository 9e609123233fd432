// Marker-set templates derived from the cmu41 template by documented placement rules.
//
// The built-in templates other than cmu41 (templates/pig-full.json, pig-lower.json,
// cluster-lower.json) are made by this code from cmu41 (tools/make_templates.cc, command in
// templates/README.md), never by hand. Every rule places a marker at a point of cmu41's rest pose
// (skeleton space: forward kinematics of the all-zero frame), computed from the rest positions of
// cmu41's markers and joints, and attaches it rigidly to one joint; labels a set shares with cmu41
// keep cmu41's attachments unchanged. The rules, per set:
//   pig-full   Plug-in Gait full body: cmu41's 28 shared labels plus LUPA/RUPA, LFRM/RFRM (shared
//              too); LASI/RASI at LFWT/RFWT and LPSI/RPSI at LBWT/RBWT (the CMU waist markers sit on
//              the same iliac spines), SACR midway between LPSI and RPSI, all on the pelvis (root);
//              LTIB/RTIB on the tibia, on the line from the knee marker to the ankle marker, two
//              thirds of the way down; RBAK where cmu41's RBAC is (the same scapula landmark), on
//              its joint. A take with SACR instead of the PSIS pair (or the pair without SACR) leaves
//              the absent ones to the calibration's missing-marker rule.
//   pig-lower  The 16 lower-body markers of pig-full and SACR, on the lower-body joints only (root,
//              hip joints, femurs, tibias, feet, toes; the other joints removed).
//   cluster-lower  A lower-body set with rigid 4-marker clusters, labelled like Qualisys' "hybrid"
//              takes: L_ASIS/R_ASIS and SACRUM as LASI/RASI/SACR; per thigh and shank a flat
//              8 x 6 cm rectangle of markers X_THIGH_1..4 / X_SHANK_1..4 (1, 2 proximal, 3, 4 distal;
//              1 and 3 on the front side) centred on the bone halfway between its joints, facing out
//              laterally (towards LTHI, resp. the knee-ankle marker line) at that marker's distance
//              from the bone plus 1 cm; X_HEEL at LHEE, X_MT_5 at LMT5, X_MT_1 at LTOE moved half the
//              LMT5-to-LTOE vector further medially, all three on the foot; same skeleton as pig-lower.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/subject/subject.h"

namespace kinrepair {

// The names derive_template knows, sorted: "cluster-lower", "pig-full", "pig-lower".
std::vector<std::string> derived_template_names();

// The template `name` made from `cmu41` (the built-in cmu41 template, or a subject with the same
// marker labels and CMU joint names) by the rules above; its name is `name`, its lab transform
// cmu41's. Throws kinrepair::Error for an unknown name (listing the known ones) and for a base
// subject lacking a marker or joint that a rule needs (naming it).
Subject derive_template(std::string_view name, const Subject& cmu41);

}  // namespace kinrepair
