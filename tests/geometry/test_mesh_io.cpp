#include "millwear/core/error.hpp"
#include "millwear/geometry/mesh_io.hpp"

#include <catch2/catch.hpp>

#include "mesh_fixtures.hpp"
#include <cstdio>
#include <fstream>
#include <string>
#include <unistd.h>

using mw::Real;
using namespace mw::geometry;

namespace {

std::string temp_path(const std::string& name) {
    return "/tmp/mw_geometry_test_" + std::to_string(::getpid()) + "_" + name;
}

std::string write_text(const std::string& name, const std::string& text) {
    const std::string p = temp_path(name);
    std::ofstream(p) << text;
    return p;
}

void same_mesh(const SurfaceMesh& a, const SurfaceMesh& b, Real tol) {
    REQUIRE(a.n_vertices() == b.n_vertices());
    REQUIRE(a.n_triangles() == b.n_triangles());
    for (int t = 0; t < a.n_triangles(); ++t) {
        for (int k = 0; k < 3; ++k) {
            CHECK((a.vertex(a.triangle(t)[k]) - b.vertex(b.triangle(t)[k])).norm() <= tol);
        }
    }
}

/// InputError thrown by f, with its record and line checked.
template <class F> void expect_input_error(F&& f, const std::string& key, std::int64_t line) {
    try {
        f();
        FAIL("no InputError");
    } catch (const mw::InputError& e) {
        INFO(e.what());
        CHECK(e.key() == key);
        CHECK(e.line() == line);
    }
}

} // namespace

TEST_CASE("STL ascii, STL binary and OFF round trips", "[geometry][io]") {
    // Coordinates exactly representable in float, so the binary round trip is exact too.
    const SurfaceMesh box = mw::test::box_mesh(-0.5, 0.25, 1.0, 1.125, -2.0, 0.0625);
    const std::string a = temp_path("box_ascii.stl"), b = temp_path("box_binary.stl"),
                      o = temp_path("box.off");
    write_stl_ascii(box, a);
    write_stl_binary(box, b);
    write_off(box, o);
    same_mesh(box, read_mesh(a), 0);
    same_mesh(box, read_mesh(b), 0);
    same_mesh(box, read_mesh(o), 0);
    CHECK(read_stl(a).n_edges() == 18); // vertices merged: a closed box has 18 edges
    CHECK(read_stl(b).n_boundary_edges() == 0);
    // Non-representable coordinates: ascii and OFF keep full double precision.
    const SurfaceMesh odd = mw::test::box_mesh(0.1, 0.7, -0.3, 1.0 / 3.0, 0.2, 2.0 / 7.0);
    write_stl_ascii(odd, a);
    write_off(odd, o);
    same_mesh(odd, read_stl(a), 0);
    same_mesh(odd, read_off(o), 0);
    write_stl_binary(odd, b);
    same_mesh(odd, read_stl(b), 1e-7);
    std::remove(a.c_str());
    std::remove(b.c_str());
    std::remove(o.c_str());
}

TEST_CASE("bad mesh files throw InputError naming record and line", "[geometry][io]") {
    const std::string stl_short = write_text("short.stl", "solid s\n"
                                                          "facet normal 0 0 1\n"
                                                          " outer loop\n"
                                                          "  vertex 0 0 0\n"
                                                          "  vertex 1 0\n"
                                                          "  vertex 0 1 0\n"
                                                          " endloop\n"
                                                          "endfacet\n"
                                                          "endsolid s\n");
    expect_input_error([&] { read_stl(stl_short); }, "facet 0", 5);
    const std::string stl_two = write_text("two.stl", "solid s\n"
                                                      "facet normal 0 0 1\n"
                                                      " outer loop\n"
                                                      "  vertex 0 0 0\n"
                                                      "  vertex 1 0 0\n"
                                                      " endloop\n"
                                                      "endfacet\n"
                                                      "endsolid s\n");
    expect_input_error([&] { read_stl(stl_two); }, "facet 0", 2);
    const std::string stl_word = write_text("word.stl", "solid s\nfacet normal 0 0 1\nouter loop\n"
                                                        "vertex 0 0 0\nvertexx 1 0 0\n");
    expect_input_error([&] { read_stl(stl_word); }, "facet 0", 5);
    const std::string stl_end = write_text("noend.stl", "solid s\n");
    expect_input_error([&] { read_stl(stl_end); }, "endsolid", 1);
    const std::string garbage = write_text("garbage.stl", std::string(100, 'x'));
    expect_input_error([&] { read_stl(garbage); }, "header", 1);
    const std::string off_index =
        write_text("index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
    expect_input_error([&] { read_off(off_index); }, "face 0", 6);
    const std::string off_number =
        write_text("number.off", "OFF\n# comment\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n");
    expect_input_error([&] { read_off(off_number); }, "vertex 1", 5);
    const std::string off_quad =
        write_text("quad.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
    expect_input_error([&] { read_off(off_quad); }, "face 0", 7);
    const std::string off_head = write_text("head.off", "NOFF\n3 1 0\n");
    expect_input_error([&] { read_off(off_head); }, "header", 1);
    expect_input_error([&] { read_mesh("/nonexistent/dir/x.stl"); }, "file", 0);
    expect_input_error([&] { read_mesh(temp_path("x.obj")); }, "file", 0);
    for (const auto& p : {stl_short, stl_two, stl_word, stl_end, garbage, off_index, off_number,
                          off_quad, off_head}) {
        std::remove(p.c_str());
    }
}
