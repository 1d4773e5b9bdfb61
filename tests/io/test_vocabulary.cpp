// The shared vocabulary (core/vocabulary.hpp): one type per choice in every module, and the
// strings name() writes are those parse() reads.
#include "millwear/contact/table.hpp"
#include "millwear/core/vocabulary.hpp"
#include "millwear/io/case.hpp"
#include "millwear/liner/lifter_grid.hpp"
#include "millwear/optimise/objective.hpp"

#include <catch2/catch.hpp>

#include <type_traits>

using namespace mw;

static_assert(
    std::is_same_v<decltype(contact::LawConfig::model), decltype(io::ContactSpec::model)>);
static_assert(
    std::is_same_v<decltype(contact::LawConfig::tensile), decltype(io::ContactSpec::tensile)>);
static_assert(std::is_same_v<liner::Discretisation, optimise::Discretisation>);
static_assert(std::is_same_v<io::Discretisation, liner::Discretisation>);
static_assert(std::is_same_v<io::Coplanarity, optimise::Coplanarity>);

namespace {
template <class E> void round_trip(std::size_t n) {
    REQUIRE(Vocabulary<E>::values.size() == n);
    for (const auto& [v, s] : Vocabulary<E>::values) {
        CHECK(name(v) == s);
        REQUIRE(parse<E>(s).has_value());
        CHECK(*parse<E>(s) == v);
    }
    CHECK_FALSE(parse<E>("no such value").has_value());
}
} // namespace

TEST_CASE("every shared choice reads back the string it is written as", "[io][vocabulary]") {
    round_trip<ContactModel>(2);
    round_trip<TensileMode>(2);
    round_trip<Discretisation>(2);
    round_trip<Coplanarity>(3);
    CHECK(name(ContactModel::hertz) == "hertz");
    CHECK(name(Coplanarity::off) == "off");
}
