#pragma once
/// \file
/// Case-file text the tests' small mills share: the linear law (k_n = 4e5 N/m) and steel balls
/// on a "liner" material with the interactions of thesis Table 7.2 (ball-ball mu 0.2, e 0.5;
/// ball-wall mu 0.2, e 0.4). A test appends its own [mill], [lifters], [charge] and the rest.

namespace mw::test {

inline constexpr const char* kSteelOnLiner = R"(
[contact]
model = "linear"
[contact.linear]
k_n = 4.0e5
[[materials]]
name = "steel"
density = 7800.0
[[materials]]
name = "liner"
[[interactions]]
pair = ["steel", "steel"]
friction = 0.2
restitution = 0.5
[[interactions]]
pair = ["steel", "liner"]
friction = 0.2
restitution = 0.4
)";

} // namespace mw::test
