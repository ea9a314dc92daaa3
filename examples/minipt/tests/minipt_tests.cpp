// minipt tests: white furnace, MIS consistency, Lambert table vs analytic
// Lambert, finite output, determinism, scene-file errors, the OBJ loader.
//
// Statistics: every comparison of two Monte Carlo estimates uses independent
// seeds and accepts |a - b| < 3 sqrt(se_a^2 + se_b^2), a two-sided level of
// 0.27 % per comparison (normal approximation, ~1e5 samples per region); each
// test states how many comparisons it makes. Seeds are fixed, so a run is
// reproducible.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>

#include "image_io.hpp"
#include "render.hpp"
#include "scene_file.hpp"
#include "tables.hpp"

#include <cmath>
#include <fstream>
#include <memory>
#include <random>
#include <string>

#include "support/temp_dir.hpp"  // tests/support: the test case's own folder

using namespace minipt;

namespace {

// fourier: Fourier materials sampled from their Fourier density (--sampler
// fourier); else from the tables' own grids, the default.
std::unique_ptr<Scene> make_scene(const std::string &text, SceneSettings *st = nullptr,
                                  bool fourier = false) {
    auto scene = std::make_unique<Scene>();
    SceneSettings local;
    LoadOptions lo;
    lo.cache_dir = default_cache_dir();
    lo.verbose = false;
    lo.fourier = fourier;
    parse_scene(text, "<test scene>", MINIPT_TEST_DIR, lo, *scene, st ? *st : local);
    scene->commit();
    return scene;
}

RenderOptions small(int w, int h, int spp, uint64_t seed) {
    RenderOptions o;
    o.width = w;
    o.height = h;
    o.spp = spp;
    o.seed = seed;
    o.threads = 2;
    o.progress = false;
    o.keep_variance = true;
    return o;
}

struct Stat {
    double mean = 0.0, se = 0.0;
    int pixels = 0;
};

// Mean over a rectangle of pixels, channel c (0..2) or luminance (c = 3, with
// the Cauchy-Schwarz bound sd(sum a_k X_k) <= sum a_k sd(X_k) for its error).
Stat region(const RenderResult &r, int x0, int y0, int x1, int y1, int c) {
    Stat s;
    double var = 0.0;
    const double a[3] = {0.2126, 0.7152, 0.0722};
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const Color v = r.image.at(x, y), e = r.variance.at(x, y);
            if (c < 3) {
                s.mean += v[c];
                var += e[c];
            } else {
                s.mean += a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
                const double sd = a[0] * std::sqrt(e[0]) + a[1] * std::sqrt(e[1]) +
                                  a[2] * std::sqrt(e[2]);
                var += sd * sd;
            }
            ++s.pixels;
        }
    s.mean /= s.pixels;
    s.se = std::sqrt(var) / s.pixels;
    return s;
}

void require_agree(const Stat &a, const Stat &b, const std::string &what) {
    const double tol = 3.0 * std::sqrt(a.se * a.se + b.se * b.se);
    INFO(what << ": " << a.mean << " +- " << a.se << " vs " << b.mean << " +- " << b.se
              << " (3 sigma = " << tol << ")");
    CHECK(std::abs(a.mean - b.mean) < tol);
    CHECK(a.se > 0.0);  // a zero error bar would make the comparison vacuous
}

// A convex object under a uniform unit environment, seen by a camera that
// frames it: every camera path bounces once and escapes.
std::string furnace_scene(const std::string &material) {
    return "camera position 0 0 3.2 target 0 0 0 fov 45\n"
           "environment constant 1 1 1\n"
           "render max_depth 8\n" +
           material + "\nsphere center 0 0 0 radius 1 material m axis 0.3 1 0.1\n";
}

// Expected furnace pixel: the directional albedo rho(wi) of the table at the
// pixel's centre ray (1 for a miss); -1 where the pixel straddles the
// silhouette (its corners do not all agree), which the test leaves out.
double expected_furnace_pixel(const Scene &scene, const RenderOptions &o, int x, int y) {
    const float aspect = float(o.width) / float(o.height);
    const float at[5][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}, {0.5f, 0.5f}};
    int hits = 0;
    Hit h;
    vec3 d;
    for (int k = 0; k < 5; ++k) {
        d = scene.camera.direction((float(x) + at[k][0]) / float(o.width),
                                   (float(y) + at[k][1]) / float(o.height), aspect);
        hits += scene.intersect(scene.camera.position, d, kInf, &h);
    }
    if (hits == 0)
        return 1.0;
    if (hits < 5)
        return -1.0;
    const Material *m = scene.material(h.material);  // h, d: the centre ray
    if (!m->is_fourier())
        return 1.0;  // albedo-1 analytic Lambert
    const vec3 wi = Frame::from_normal_tangent(h.ns, h.tangent).to_local(-d);
    return fbsdf::BSDF<double>(*m->table()).rho(wi.z, fbsdf::azimuth<double>(wi.y, wi.x));
}

void run_furnace(const std::string &material, double min_albedo) {
    auto scene = make_scene(furnace_scene(material));
    const RenderOptions o = small(24, 24, 128, 11);
    const RenderResult r = render(*scene, o);
    CHECK(r.stats.nonfinite == 0);
    double rendered = 0.0, expected = 0.0, var = 0.0, worst_z = -1e30, min_exp = 1e30;
    int n = 0;
    for (int y = 0; y < o.height; ++y)
        for (int x = 0; x < o.width; ++x) {
            const double e = expected_furnace_pixel(*scene, o, x, y);
            if (e < 0.0)
                continue;
            const double v = r.image.at(x, y).g, sd = std::sqrt(r.variance.at(x, y).g);
            rendered += v;
            expected += e;
            var += sd * sd;
            min_exp = std::min(min_exp, e);
            ++n;
            // Above 1 by more than 5 of its own standard errors: energy created.
            if (sd > 0.0)
                worst_z = std::max(worst_z, (v - 1.0) / sd);
            else
                CHECK(v <= 1.0 + 1e-5);
        }
    REQUIRE(n > 200);
    rendered /= n;
    expected /= n;
    const double se = std::sqrt(var) / n;
    INFO(material << ": rendered " << rendered << " +- " << se << ", expected albedo " << expected
                  << ", lowest albedo " << min_exp << ", worst (v - 1)/sd " << worst_z);
    CHECK(std::abs(rendered - expected) < 3.0 * se + 1e-6);
    CHECK(se > 0.0);
    CHECK(worst_z < 5.0);
    CHECK(min_exp > min_albedo);  // the material really is (nearly) non-absorbing
    CHECK(expected <= 1.0 + 1e-3);
}

}  // namespace

TEST_CASE("white furnace: albedo-1 Lambert table and analytic Lambert render 1", "[furnace]") {
    // 1 comparison per material at 0.27 %.
    run_furnace("material m lambert_table 1 1 1", 0.99);
    run_furnace("material m lambert 1 1 1", 0.99);
}

TEST_CASE("white furnace: perfect conductor (k = infinity) renders its albedo, never above 1",
          "[furnace]") {
    if (!have_projection()) {
        WARN("skipped: minipt built without fourierbsdf/project.hpp");
        return;
    }
    // Single-scattering microfacets lose some energy at grazing angles: the
    // expected value is the table's own albedo, at least 0.8 at alpha 0.2.
    run_furnace("material m conductor metal mirror alpha 0.2 nodes 64 order_d 64", 0.8);
    run_furnace("material m conductor metal mirror alpha_u 0.12 alpha_v 0.3 nodes 48 order_d 32 "
                "order_s 4",
                0.8);
}

namespace {

const char *mis_scene_base = R"(
camera position 0 1.0 3.2 target 0 0.45 0 fov 40
environment sky intensity 0.6 sun_intensity 0
material floor lambert 0.6 0.6 0.6
quad center 0 0 0 u 3 0 0 v 0 0 -3 material floor
sphere center 0 0.5 0 radius 0.5 material m
light quad center 0.8 1.8 0.8 u 0.5 0 0 v 0 -0.35 0.35 radiance 6 6 6
)";

void run_mis(const std::string &material, bool fourier = false) {
    // The material line comes before the sphere that uses it.
    auto scene = make_scene(material + "\n" + mis_scene_base, nullptr, fourier);
    RenderOptions o = small(24, 16, 1024, 21);
    o.strategy = Strategy::Mis;
    const RenderResult mis = render(*scene, o);
    o.strategy = Strategy::Bsdf;
    o.seed = 22;
    const RenderResult bsdf = render(*scene, o);
    o.strategy = Strategy::Light;
    o.seed = 23;
    const RenderResult light = render(*scene, o);
    CHECK(mis.stats.nonfinite + bsdf.stats.nonfinite + light.stats.nonfinite == 0);
    // 4 quadrants x 2 pairs = 8 comparisons per material: family-wise level
    // about 2.1 % (1024 spp, so that the heavy tail of BSDF-only sampling of
    // the small light is averaged down).
    for (int q = 0; q < 4; ++q) {
        const int x0 = (q % 2) * 12, y0 = (q / 2) * 8;
        const Stat a = region(mis, x0, y0, x0 + 12, y0 + 8, 3);
        const Stat b = region(bsdf, x0, y0, x0 + 12, y0 + 8, 3);
        const Stat c = region(light, x0, y0, x0 + 12, y0 + 8, 3);
        require_agree(a, b, material + ", quadrant " + std::to_string(q) + ", MIS vs BSDF only");
        require_agree(a, c, material + ", quadrant " + std::to_string(q) + ", MIS vs light only");
        // MIS should not be noisier than the worse of the two.
        CHECK(a.se <= std::max(b.se, c.se) * 1.05);
    }
}

}  // namespace

TEST_CASE("MIS consistency: BSDF-only, light-only and MIS agree (Lambert table)", "[mis]") {
    run_mis("material m lambert_table 0.8 0.5 0.3");
}

TEST_CASE("MIS consistency with the Fourier density (rough gold, glass)", "[mis]") {
    if (!have_projection()) {
        WARN("skipped: minipt built without fourierbsdf/project.hpp");
        return;
    }
    run_mis("material m conductor metal Au alpha 0.25 nodes 64 order_d 64", true);
    run_mis("material m dielectric eta 1.5 alpha 0.3 nodes 48 order_d 48", true);
}

TEST_CASE("MIS consistency: BSDF-only, light-only and MIS agree with the default grids (rough "
          "gold, glass, anisotropic gold)",
          "[mis]") {
    if (!have_projection()) {
        WARN("skipped: minipt built without fourierbsdf/project.hpp");
        return;
    }
    run_mis("material m conductor metal Au alpha 0.25 nodes 64 order_d 64");
    run_mis("material m dielectric eta 1.5 alpha 0.3 nodes 48 order_d 48");
    run_mis("material m conductor metal Au alpha_u 0.15 alpha_v 0.35 nodes 32 order_d 32 "
            "order_s 4");
}

TEST_CASE("MIS consistency under an EXR environment map with a bright spot", "[mis]") {
    // A 64 x 32 equirectangular map: a vertical gradient, a dim ground, and a
    // bright 3 x 3 pixel patch, written here and read back through the scene file.
    Image env;
    env.width = 64;
    env.height = 32;
    env.pixels.assign(64 * 32, Color(0.0f));
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 64; ++x)
            env.at(x, y) = y < 16 ? Color(0.3f + 0.04f * float(y), 0.5f, 0.9f) : Color(0.1f);
    for (int y = 6; y < 9; ++y)
        for (int x = 10; x < 13; ++x) env.at(x, y) = Color(60.0f, 50.0f, 40.0f);
    const std::string path = fbsdf_test::case_temp_dir(MINIPT_TEST_OUTPUT_DIR) + "/env.exr";
    write_exr(path, env);
    auto scene = make_scene("camera position 0 1.0 3.2 target 0 0.45 0 fov 40\n"
                            "environment map " + path + " scale 1 rotate 30\n"
                            "material floor lambert 0.6 0.6 0.6\n"
                            "material m lambert_table 0.8 0.5 0.3\n"
                            "quad center 0 0 0 u 3 0 0 v 0 0 -3 material floor\n"
                            "sphere center 0 0.5 0 radius 0.5 material m\n");
    RenderOptions o = small(24, 16, 1024, 51);
    const RenderResult mis = render(*scene, o);
    o.strategy = Strategy::Bsdf;
    o.seed = 52;
    const RenderResult bsdf = render(*scene, o);
    o.strategy = Strategy::Light;
    o.seed = 53;
    const RenderResult light = render(*scene, o);
    // 4 quadrants x 2 pairs = 8 comparisons: family-wise level about 2.1 %.
    for (int q = 0; q < 4; ++q) {
        const int x0 = (q % 2) * 12, y0 = (q / 2) * 8;
        const Stat a = region(mis, x0, y0, x0 + 12, y0 + 8, 3);
        require_agree(a, region(bsdf, x0, y0, x0 + 12, y0 + 8, 3),
                      "environment map, quadrant " + std::to_string(q) + ", MIS vs BSDF only");
        require_agree(a, region(light, x0, y0, x0 + 12, y0 + 8, 3),
                      "environment map, quadrant " + std::to_string(q) + ", MIS vs light only");
    }
}

TEST_CASE("Lambert table: eval and pdf equal the analytic Lambert", "[lambert]") {
    const Color albedo(0.8f, 0.5f, 0.3f);
    const fbsdf::Table t = make_lambert_table(albedo);
    // The Fourier density: pdf = F / rho exactly (the default grid's density
    // is piecewise constant, with a uniform lobe on the other side).
    const fbsdf::BSDF<float> bsdf(t, fbsdf::Density::fourier);
    std::mt19937 gen(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    int checked = 0;
    for (int k = 0; k < 2000; ++k) {
        const vec3 wi = sample_uniform_sphere(u(gen), u(gen));
        const vec3 wo = sample_uniform_sphere(u(gen), u(gen));
        if (std::abs(wi.z) < 2e-3f)  // within the first node of grazing: the spline's step
            continue;
        const auto ep = bsdf.eval_pdf(wi, wo);
        const bool refl = wi.z * wo.z > 0.0f;
        const float c = refl ? std::abs(wo.z) / kPi : 0.0f;
        INFO("wi " << wi.x << " " << wi.y << " " << wi.z << ", wo " << wo.x << " " << wo.y << " "
                   << wo.z);
        REQUIRE(ep.value[0] == Approx(albedo.r * c).margin(2e-5));
        REQUIRE(ep.value[1] == Approx(albedo.g * c).margin(2e-5));
        REQUIRE(ep.value[2] == Approx(albedo.b * c).margin(2e-5));
        REQUIRE(ep.pdf == Approx(c).margin(2e-5));
        ++checked;
    }
    CHECK(checked > 1900);
}

TEST_CASE("Lambert table renders the same image as the analytic Lambert", "[lambert]") {
    const std::string rest = R"(
camera position 0 1.0 3.2 target 0 0.45 0 fov 40
environment sky intensity 0.8 sun_intensity 30 sun_radius 4
material floor lambert 0.6 0.6 0.6
quad center 0 0 0 u 3 0 0 v 0 0 -3 material floor
sphere center 0 0.5 0 radius 0.5 material m
light quad center 0.8 1.8 0.8 u 0.5 0 0 v 0 -0.35 0.35 radiance 6 6 6
)";
    auto analytic = make_scene("material m lambert 0.8 0.5 0.3\n" + rest);
    auto table = make_scene("material m lambert_table 0.8 0.5 0.3\n" + rest);
    const RenderResult a = render(*analytic, small(24, 16, 256, 31));
    const RenderResult b = render(*table, small(24, 16, 256, 32));
    // Luminance of 4 quadrants = 4 comparisons: family-wise level about 1.1 %.
    for (int q = 0; q < 4; ++q) {
        const int x0 = (q % 2) * 12, y0 = (q / 2) * 8;
        require_agree(region(a, x0, y0, x0 + 12, y0 + 8, 3), region(b, x0, y0, x0 + 12, y0 + 8, 3),
                      "quadrant " + std::to_string(q));
    }
    if (have_projection()) {
        auto projected = make_scene("material m projected_lambert 0.8 0.5 0.3 nodes 32\n" + rest);
        const RenderResult p = render(*projected, small(24, 16, 256, 33));
        for (int q = 0; q < 4; ++q) {
            const int x0 = (q % 2) * 12, y0 = (q / 2) * 8;
            require_agree(region(a, x0, y0, x0 + 12, y0 + 8, 3),
                          region(p, x0, y0, x0 + 12, y0 + 8, 3),
                          "projected table, quadrant " + std::to_string(q));
        }
    } else {
        WARN("projected Lambert table skipped: minipt built without fourierbsdf/project.hpp");
    }
}

namespace {
void require_finite(const Image &img) {
    size_t bad = 0;
    for (const Color &c : img.pixels)
        bad += !(is_finite(c) && c.r >= 0.0f && c.g >= 0.0f && c.b >= 0.0f);
    INFO(bad << " of " << img.pixels.size() << " pixels are NaN, Inf or negative");
    CHECK(bad == 0);
}
}  // namespace

TEST_CASE("no NaN or Inf in any pixel of the default scene", "[finite]") {
    std::string text = kDefaultScene;
    if (!have_projection()) {
        WARN("default scene materials replaced by Lambert tables: no fourierbsdf/project.hpp");
        std::string out;
        std::istringstream in(text);
        for (std::string line; std::getline(in, line);) {
            std::istringstream ls(line);
            std::string kw, name, type;
            ls >> kw >> name >> type;
            if (kw == "material" && type != "lambert")
                line = "material " + name + " lambert_table 0.5 0.5 0.5";
            out += line + "\n";
        }
        text = out;
    }
    auto scene = make_scene(text);
    const RenderResult r = render(*scene, small(48, 27, 8, 41));
    require_finite(r.image);
    CHECK(r.stats.nonfinite == 0);  // render() zeroes them: count them at the source too
    CHECK(region(r, 0, 0, 48, 27, 3).mean > 0.01);  // something was rendered
}

TEST_CASE("rendering is deterministic: same seed, any thread count, same image", "[determinism]") {
    auto scene = make_scene(std::string("material m lambert_table 0.8 0.5 0.3\n") + mis_scene_base);
    RenderOptions o = small(20, 12, 16, 7);
    o.threads = 1;
    const RenderResult a = render(*scene, o);
    o.threads = 2;
    const RenderResult b = render(*scene, o);
    o.threads = 3;
    const RenderResult c = render(*scene, o);
    o.seed = 8;
    const RenderResult d = render(*scene, o);
    size_t diff_ab = 0, diff_ac = 0, diff_ad = 0;
    for (size_t k = 0; k < a.image.pixels.size(); ++k) {
        diff_ab += a.image.pixels[k] != b.image.pixels[k];
        diff_ac += a.image.pixels[k] != c.image.pixels[k];
        diff_ad += a.image.pixels[k] != d.image.pixels[k];
    }
    CHECK(diff_ab == 0);
    CHECK(diff_ac == 0);
    CHECK(diff_ad > a.image.pixels.size() / 2);  // another seed is another image
    CHECK(a.stats.rays == b.stats.rays);
}

TEST_CASE("scene files: OBJ meshes load; errors name the line and what was expected", "[scene]") {
    {
        auto scene = std::make_unique<Scene>();
        SceneSettings st;
        LoadOptions lo;
        lo.verbose = false;
        load_scene_file(std::string(MINIPT_TEST_DIR) + "/cube.scene", lo, *scene, st);
        scene->commit();
        REQUIRE(scene->shapes().size() == 3);
        const Shape &cube = scene->shapes()[1];
        CHECK(cube.mesh.triangles.size() == 12);
        CHECK(cube.mesh.tri_material.size() == 12);
        CHECK(cube.mesh.tri_material[0] == scene->find_material("red"));
        CHECK(cube.mesh.tri_material[11] == scene->find_material("white"));
        CHECK(cube.mesh.tangents.size() == cube.mesh.positions.size());
        CHECK(st.render.width == 32);
        st.render.progress = false;
        const RenderResult r = render(*scene, st.render);
        require_finite(r.image);
    }
    auto error_of = [](const std::string &text) {
        try {
            make_scene(text);
        } catch (const std::exception &e) {
            return std::string(e.what());
        }
        return std::string("(no error)");
    };
    using Catch::Matchers::Contains;
    CHECK_THAT(error_of("material m lambert 1 1\n"),
               Contains("<test scene>:1") && Contains("number"));
    CHECK_THAT(error_of("\nsphere radius 1 material nope\n"),
               Contains(":2") && Contains("unknown material 'nope'"));
    CHECK_THAT(error_of("camera fov 500\n"), Contains("fov"));
    CHECK_THAT(error_of("material m lambert 1 1 1\nsphere radius 1 material m colour 1\n"),
               Contains("unknown key 'colour'") && Contains("radius"));
    CHECK_THAT(error_of("material m table does_not_exist.bsdf\n"),
               Contains("does_not_exist.bsdf") && Contains("cannot open"));
    CHECK_THAT(error_of("mesh missing.obj material m\n"), Contains("unknown material"));
    CHECK_THAT(error_of("material m lambert 1 1 1\nmesh missing.obj material m\n"),
               Contains("missing.obj"));
    CHECK_THAT(error_of("frobnicate 1 2 3\n"), Contains("unknown statement 'frobnicate'"));
    CHECK_THAT(error_of("light quad center 0 1 0 u 1 0 0 v 0 0 1\n"), Contains("radiance"));
    CHECK_THAT(error_of("render strategy best\n"), Contains("mis, bsdf or light"));
}

TEST_CASE("the OBJ loader rejects bad faces with file and line", "[scene]") {
    const std::string path = fbsdf_test::case_temp_dir(MINIPT_TEST_OUTPUT_DIR) + "/bad.obj";
    {
        std::ofstream f(path);
        f << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n";
    }
    try {
        load_obj(path, nullptr);
        FAIL("no error for an out-of-range index");
    } catch (const std::exception &e) {
        CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains("bad.obj:5") &&
                                              Catch::Matchers::Contains("out of range"));
    }
}

TEST_CASE("the command-line render wrote a finite EXR and a PNG", "[cli]") {
    const std::string exr = std::string(MINIPT_TEST_OUTPUT_DIR) + "/cli.exr";
    const Image img = read_exr(exr);
    CHECK(img.width == 40);
    CHECK(img.height == 24);
    require_finite(img);
    std::ifstream png(std::string(MINIPT_TEST_OUTPUT_DIR) + "/cli.png", std::ios::binary);
    char magic[8] = {};
    png.read(magic, 8);
    CHECK(std::string(magic + 1, 3) == "PNG");
}

TEST_CASE("docs/minipt.md lists the built-in default scene verbatim", "[scene]") {
    std::ifstream in(std::string(MINIPT_TEST_DIR) + "/../../../docs/minipt.md");
    REQUIRE(in);
    std::string line, listing;
    bool inside = false, fence = false;
    while (std::getline(in, line)) {
        if (line == "<!-- default-scene-begin -->")
            inside = true;
        else if (line == "<!-- default-scene-end -->")
            inside = false;
        else if (inside && line.rfind("```", 0) == 0)
            fence = !fence;
        else if (inside && fence)
            listing += line + "\n";
    }
    CHECK(listing == kDefaultScene);
}

TEST_CASE("conductor 'ior' gives the table of the named metal with those indices", "[scene]") {
    if (!have_projection()) {
        WARN("skipped: minipt built without fourierbsdf/project.hpp");
        return;
    }
    SceneSettings st;
    auto a = make_scene("material m conductor metal Cu alpha 0.3 nodes 16 order_d 16\n", &st);
    auto b = make_scene("material m conductor ior 0.27105 0.67693 1.31640 3.6092 2.6248 2.2921 "
                        "alpha 0.3 nodes 16 order_d 16\n",
                        &st);
    const fbsdf::TableData &da = a->materials()[0].table()->data();
    const fbsdf::TableData &db = b->materials()[0].table()->data();
    REQUIRE(da.coeffs.size() > 0);
    REQUIRE(da.coeffs.size() == db.coeffs.size());
    // The scene file reads the indices as float, the metal table holds doubles.
    double worst = 0.0;
    for (size_t k = 0; k < da.coeffs.size(); ++k)
        worst = std::max(worst, double(std::abs(da.coeffs[k] - db.coeffs[k])));
    CHECK(worst < 1e-5);
    auto c = make_scene("material m conductor metal Au alpha 0.3 nodes 16 order_d 16\n", &st);
    CHECK(c->materials()[0].table()->data().coeffs != da.coeffs);
}
