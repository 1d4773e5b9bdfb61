#pragma once
/// \file
/// The choices that several modules share, one enum each, with the strings a case file, the
/// command line and the result files spell them with: name() and parse<E>() are each other's
/// inverse over the values of names<E>().
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>
#include <utility>

namespace mw {

/// The contact law (contact.model; docs/contact.md).
enum class ContactModel : std::uint8_t { linear, hertz };
/// `clamp`: F_n >= 0 (default); `allow`: the dashpot may pull at the end of a contact
/// (contact.tensile).
enum class TensileMode : std::uint8_t { clamp, allow };
/// How wear moves a lifter's nodes (thesis 4.5.2.1 and 4.5.2.2; wear.discretisation).
enum class Discretisation : std::uint8_t {
    vertical, ///< node i keeps its s (along its own constant-s line)
    radial    ///< node i moves on the line through its initial (s, h) and the pivot (eq. 4.17)
};
/// How the four new corners of a 3D cell are kept in one plane (docs/physics.md §7, (4.20);
/// wear.objective.coplanarity).
enum class Coplanarity : std::uint8_t {
    enforce, ///< equality constraints c(i,j) = 0 (method of multipliers, or TAOALMM)
    penalty, ///< coplanarity_weight * sum c^2 added to S^2
    off      ///< no coplanarity condition
};

/// The values of an enum with their strings, in declaration order.
template <class E> struct Vocabulary;
template <> struct Vocabulary<ContactModel> {
    static constexpr std::array<std::pair<ContactModel, std::string_view>, 2> values{
        {{ContactModel::linear, "linear"}, {ContactModel::hertz, "hertz"}}};
};
template <> struct Vocabulary<TensileMode> {
    static constexpr std::array<std::pair<TensileMode, std::string_view>, 2> values{
        {{TensileMode::clamp, "clamp"}, {TensileMode::allow, "allow"}}};
};
template <> struct Vocabulary<Discretisation> {
    static constexpr std::array<std::pair<Discretisation, std::string_view>, 2> values{
        {{Discretisation::vertical, "vertical"}, {Discretisation::radial, "radial"}}};
};
template <> struct Vocabulary<Coplanarity> {
    static constexpr std::array<std::pair<Coplanarity, std::string_view>, 3> values{
        {{Coplanarity::enforce, "enforce"},
         {Coplanarity::penalty, "penalty"},
         {Coplanarity::off, "off"}}};
};

/// An enum of the vocabulary.
template <class E>
concept VocabularyEnum = requires {
    Vocabulary<E>::values;
};

/// The string of a value.
template <VocabularyEnum E> constexpr std::string_view name(E e) noexcept {
    for (const auto& [v, s] : Vocabulary<E>::values)
        if (v == e) return s;
    return "?";
}
/// The value a string names, or none.
template <VocabularyEnum E> constexpr std::optional<E> parse(std::string_view s) noexcept {
    for (const auto& [v, t] : Vocabulary<E>::values)
        if (t == s) return v;
    return std::nullopt;
}

} // namespace mw
