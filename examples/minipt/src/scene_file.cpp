#include "scene_file.hpp"

#include "tables.hpp"

#include <glm/gtc/matrix_transform.hpp>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace minipt {

// Kept verbatim in docs/minipt.md (a test compares the two).
const char *const kDefaultScene = R"(# minipt default scene: four spheres on a checkered floor,
# lit by a procedural sky with a sun and by one square area light.
film width 640 height 360 spp 128
render max_depth 12 clamp 6
camera position 0 1.25 4.6 target 0 0.42 0 up 0 1 0 fov 34

environment sky intensity 0.6 sun_direction -0.55 0.5 0.45 sun_intensity 150 sun_radius 2.5 \
    zenith 0.25 0.33 0.48 horizon 0.72 0.75 0.8 sun_color 1 0.85 0.65

material floor_light lambert 0.55 0.55 0.53
material floor_dark  lambert 0.1 0.11 0.13
# Projected onto the Fourier basis at startup (cached in the build folder);
# nodes and orders are capped so that projecting takes seconds, not minutes.
material gold    conductor metal Au alpha 0.18 nodes 80 order_d 100
material brushed conductor metal Al alpha_u 0.12 alpha_v 0.4 nodes 48 order_d 32 order_s 4
material glass   dielectric eta 1.5 alpha 0.15 nodes 64 order_d 64
# A layered material (fbsdf::make_layered): a rough clear coat over a red
# Lambert base.
material coated  layered layer dielectric eta=1.5 alpha=0.1 layer lambert albedo=0.7,0.12,0.1 \
    nodes 80 orders 128

quad center 0 0 0 u 40 0 0 v 0 0 -40 material floor_light checker floor_dark divisions 80
sphere center -1.8 0.55 0 radius 0.55 material gold
sphere center -0.6 0.55 0 radius 0.55 material brushed axis 0.3 1 0.2
sphere center  0.6 0.55 0 radius 0.55 material glass
sphere center  1.8 0.55 0 radius 0.55 material coated
light quad center 1.5 3.2 2.2 u 0.6 0 0 v 0 -0.42 0.42 radiance 20 16 11
)";

namespace {

class Parser {
public:
    Parser(const std::string &name, const std::string &base_dir, const LoadOptions &lo,
           Scene &scene, SceneSettings &settings)
        : name_(name), base_(base_dir), lo_(lo), scene_(scene), st_(settings) {}

    void run(const std::string &text) {
        std::istringstream in(text);
        std::string line, part;
        while (std::getline(in, line)) {
            ++line_no_;
            size_t hash = line.find('#');
            if (hash != std::string::npos)
                line.resize(hash);
            // A backslash at the end of a line continues the statement on the next one.
            auto trim = [](std::string &t) {
                while (!t.empty() && std::isspace(static_cast<unsigned char>(t.back())))
                    t.pop_back();
            };
            trim(line);
            while (!line.empty() && line.back() == '\\' && std::getline(in, part)) {
                ++line_no_;
                line.back() = ' ';
                hash = part.find('#');
                line += hash == std::string::npos ? part : part.substr(0, hash);
                trim(line);
            }
            std::istringstream ss(line);
            tok_.clear();
            pos_ = 0;
            for (std::string t; ss >> t;) tok_.push_back(t);
            if (tok_.empty())
                continue;
            statement();
        }
    }

private:
    std::runtime_error fail(const std::string &msg) const {
        return std::runtime_error(name_ + ":" + std::to_string(line_no_) + ": " + msg);
    }
    bool more() const { return pos_ < tok_.size(); }
    std::string word(const char *what) {
        if (!more())
            throw fail(std::string("expected ") + what + " after '" + tok_.back() + "'");
        return tok_[pos_++];
    }
    float number(const std::string &key) {
        const std::string t = word(("a number for '" + key + "'").c_str());
        char *end = nullptr;
        errno = 0;
        const float v = std::strtof(t.c_str(), &end);
        if (end == t.c_str() || *end != 0 || errno == ERANGE || !std::isfinite(v))
            throw fail("'" + key + "': expected a finite number, got '" + t + "'");
        return v;
    }
    float positive(const std::string &key) {
        const float v = number(key);
        if (!(v > 0.0f))
            throw fail("'" + key + "': expected a positive number, got " + tok_[pos_ - 1]);
        return v;
    }
    int integer(const std::string &key, int lo, int hi) {
        const float v = number(key);
        if (v != std::floor(v) || v < float(lo) || v > float(hi))
            throw fail("'" + key + "': expected an integer in [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "], got " + tok_[pos_ - 1]);
        return int(v);
    }
    vec3 vector3(const std::string &key) {
        const float x = number(key), y = number(key), z = number(key);
        return {x, y, z};
    }
    Color color(const std::string &key) {
        const vec3 c = vector3(key);
        if (c.x < 0.0f || c.y < 0.0f || c.z < 0.0f)
            throw fail("'" + key + "': expected three non-negative numbers");
        return c;
    }
    vec3 direction(const std::string &key) {
        const vec3 v = vector3(key);
        if (!(glm::length(v) > 0.0f))
            throw fail("'" + key + "': expected a non-zero vector");
        return glm::normalize(v);
    }
    std::string path(const std::string &p) const {
        namespace fs = std::filesystem;
        return fs::path(p).is_absolute() || base_.empty() ? p : (fs::path(base_) / p).string();
    }
    int material_ref(const std::string &key) {
        const std::string n = word(("a material name for '" + key + "'").c_str());
        const int m = scene_.find_material(n);
        if (m < 0)
            throw fail("unknown material '" + n + "' (define it with 'material " + n +
                       " ...' before using it)");
        return m;
    }
    // Runs handler(key) for each remaining "key values..." group; the handler
    // returns false for a key it does not know.
    void keys(const std::string &what, const std::string &known,
              const std::function<bool(const std::string &)> &handler) {
        while (more()) {
            const std::string k = tok_[pos_++];
            if (!handler(k))
                throw fail(what + ": unknown key '" + k + "' (expected one of: " + known + ")");
        }
    }

    void statement() {
        const std::string cmd = word("a statement");
        if (cmd == "film")
            film();
        else if (cmd == "render")
            render();
        else if (cmd == "camera")
            camera();
        else if (cmd == "environment")
            environment();
        else if (cmd == "material")
            material();
        else if (cmd == "sphere" || cmd == "quad" || cmd == "torus" || cmd == "mesh")
            shape(cmd, false);
        else if (cmd == "light")
            shape(word("a light shape (quad or mesh)"), true);
        else
            throw fail("unknown statement '" + cmd +
                       "' (expected film, render, camera, environment, material, sphere, quad, "
                       "torus, mesh or light)");
    }

    void film() {
        keys("film", "width, height, spp", [&](const std::string &k) {
            if (k == "width")
                st_.render.width = integer(k, 1, 16384);
            else if (k == "height")
                st_.render.height = integer(k, 1, 16384);
            else if (k == "spp")
                st_.render.spp = integer(k, 1, 1 << 20);
            else
                return false;
            return true;
        });
    }

    void render() {
        keys("render", "max_depth, rr_depth, clamp, strategy, seed, exposure",
             [&](const std::string &k) {
                 if (k == "max_depth")
                     st_.render.max_depth = integer(k, 0, 1024);
                 else if (k == "rr_depth")
                     st_.render.rr_depth = integer(k, 1, 1024);
                 else if (k == "clamp")
                     st_.render.clamp = number(k);
                 else if (k == "seed")
                     st_.render.seed = uint64_t(integer(k, 0, 1 << 30));
                 else if (k == "exposure")
                     st_.exposure = positive(k);
                 else if (k == "strategy") {
                     const std::string s = word("mis, bsdf or light");
                     if (s == "mis")
                         st_.render.strategy = Strategy::Mis;
                     else if (s == "bsdf")
                         st_.render.strategy = Strategy::Bsdf;
                     else if (s == "light")
                         st_.render.strategy = Strategy::Light;
                     else
                         throw fail("strategy: expected mis, bsdf or light, got '" + s + "'");
                 } else
                     return false;
                 return true;
             });
    }

    void camera() {
        Camera &c = scene_.camera;
        keys("camera", "position, target, up, fov", [&](const std::string &k) {
            if (k == "position")
                c.position = vector3(k);
            else if (k == "target")
                c.target = vector3(k);
            else if (k == "up")
                c.up = direction(k);
            else if (k == "fov") {
                c.fov_deg = number(k);
                if (!(c.fov_deg > 0.0f && c.fov_deg < 179.0f))
                    throw fail("fov: expected degrees in (0, 179)");
            } else
                return false;
            return true;
        });
        if (!(glm::length(c.target - c.position) > 0.0f) ||
            !(glm::length(glm::cross(c.target - c.position, c.up)) > 0.0f))
            throw fail("camera: target must differ from position and not lie along 'up'");
    }

    void environment() {
        const std::string kind = word("constant, sky or map");
        if (kind == "constant") {
            scene_.set_environment(Environment::constant(color("constant")));
            keys("environment constant", "(none)", [](const std::string &) { return false; });
        } else if (kind == "sky") {
            SkyParams p;
            keys("environment sky",
                 "intensity, sun_direction, sun_intensity, sun_radius, sun_color, zenith, "
                 "horizon, ground",
                 [&](const std::string &k) {
                     if (k == "intensity")
                         p.intensity = number(k);
                     else if (k == "sun_direction")
                         p.sun_direction = direction(k);
                     else if (k == "sun_intensity")
                         p.sun_intensity = number(k);
                     else if (k == "sun_radius")
                         p.sun_radius_deg = positive(k);
                     else if (k == "sun_color")
                         p.sun = color(k);
                     else if (k == "zenith")
                         p.zenith = color(k);
                     else if (k == "horizon")
                         p.horizon = color(k);
                     else if (k == "ground")
                         p.ground = color(k);
                     else
                         return false;
                     return true;
                 });
            scene_.set_environment(Environment::sky(p));
        } else if (kind == "map") {
            const std::string file = path(word("an OpenEXR file"));
            float scale = 1.0f, rotate = 0.0f;
            keys("environment map", "scale, rotate", [&](const std::string &k) {
                if (k == "scale")
                    scale = number(k);
                else if (k == "rotate")
                    rotate = number(k);
                else
                    return false;
                return true;
            });
            Image img = read_exr(file);
            scene_.set_environment(
                Environment::image(img.width, img.height, std::move(img.pixels), scale, rotate));
        } else {
            throw fail("environment: expected constant, sky or map, got '" + kind + "'");
        }
    }

    void material() {
        const std::string name = word("a material name");
        const std::string type = word("a material type");
        std::shared_ptr<const fbsdf::Table> table;
        std::string source;
        if (type == "lambert") {
            const Color a = color("lambert");
            keys("material lambert", "(none)", [](const std::string &) { return false; });
            scene_.add_material(name, Material::lambert(a));
            report(name, scene_.materials()[size_t(scene_.find_material(name))].description());
            return;
        }
        if (type == "lambert_table") {
            const Color a = color("lambert_table");
            keys("material lambert_table", "(none)", [](const std::string &) { return false; });
            table = std::make_shared<const fbsdf::Table>(make_lambert_table(a));
            source = "(exact Lambert table made in code)";
        } else if (type == "table") {
            const std::string file = path(word("a .bsdf or .fbsdf file"));
            keys("material table", "(none)", [](const std::string &) { return false; });
            try {
                table = std::make_shared<const fbsdf::Table>(fbsdf::Table::load(file));
            } catch (const std::exception &e) {
                throw fail(std::string("material '") + name + "': " + e.what());
            }
            source = file;
        } else if (type == "conductor" || type == "dielectric" || type == "projected_lambert") {
            AnalyticSpec spec;
            spec.model = type == "conductor"    ? AnalyticSpec::Model::Conductor
                         : type == "dielectric" ? AnalyticSpec::Model::Dielectric
                                                : AnalyticSpec::Model::Lambert;
            if (spec.model == AnalyticSpec::Model::Lambert)
                spec.albedo = color("projected_lambert");
            keys("material " + type,
                 "metal, ior, alpha, alpha_u, alpha_v, eta, distribution, nodes, order_d, "
                 "order_s, tolerance",
                 [&](const std::string &k) {
                     if (k == "metal" && spec.model == AnalyticSpec::Model::Conductor)
                         spec.metal = word("a metal name (Au, Ag, Al, Cu, Cr, mirror)");
                     else if (k == "ior" && spec.model == AnalyticSpec::Model::Conductor) {
                         spec.custom_ior = true;  // eta R G B, then k R G B
                         spec.ior_eta = color(k);
                         spec.ior_k = color(k);
                     }
                     else if (k == "alpha")
                         spec.alpha_u = spec.alpha_v = positive(k);
                     else if (k == "alpha_u")
                         spec.alpha_u = positive(k);
                     else if (k == "alpha_v")
                         spec.alpha_v = positive(k);
                     else if (k == "eta" && spec.model == AnalyticSpec::Model::Dielectric)
                         spec.eta = positive(k);
                     else if (k == "distribution") {
                         const std::string d = word("ggx or beckmann");
                         if (d != "ggx" && d != "beckmann")
                             throw fail("distribution: expected ggx or beckmann, got '" + d + "'");
                         spec.ggx = d == "ggx";
                     } else if (k == "nodes")
                         spec.nodes = integer(k, 0, 4096);
                     else if (k == "order_d")
                         spec.max_order_d = integer(k, 0, fbsdf::kMaxOrderD);
                     else if (k == "order_s")
                         spec.max_order_s = integer(k, 0, fbsdf::kMaxOrderS);
                     else if (k == "tolerance")
                         spec.tolerance = positive(k);
                     else
                         return false;
                     return true;
                 });
            try {
                table = project_cached(spec, lo_.cache_dir, &source);
            } catch (const std::exception &e) {
                throw fail(std::string("material '") + name + "': " + e.what());
            }
            source = type + " (" + source + ")";
        } else if (type == "layered") {
            // layer KIND key=value ... (the specs of `fbsdf make layered`, top
            // to bottom), then the options nodes, orders, tolerance.
            LayeredSpec spec;
            keys("material layered", "layer, nodes, orders, tolerance",
                 [&](const std::string &k) {
                     if (k == "layer") {
                         std::string text =
                             word("a layer kind (dielectric, conductor, lambert, medium)");
                         while (more() && tok_[pos_].find('=') != std::string::npos)
                             text += " " + tok_[pos_++];
                         spec.layers.push_back(text);
                     } else if (k == "nodes")
                         spec.nodes = integer(k, 0, 512);
                     else if (k == "orders")
                         spec.max_orders = integer(k, 0, fbsdf::kMaxOrderD);
                     else if (k == "tolerance")
                         spec.tolerance = positive(k);
                     else
                         return false;
                     return true;
                 });
            if (spec.layers.empty())
                throw fail("material '" + name + "': layered: expected 'layer KIND key=value ...'");
            try {
                table = layered_cached(spec, lo_.cache_dir, &source);
            } catch (const std::exception &e) {
                throw fail(std::string("material '") + name + "': " + e.what());
            }
            source = "layered (" + source + ")";
        } else {
            throw fail("material '" + name + "': unknown type '" + type +
                       "' (expected lambert, lambert_table, table, conductor, dielectric, "
                       "projected_lambert or layered)");
        }
        const int id = scene_.add_material(
            name, Material::fourier(table, source,
                                    lo_.fourier ? fbsdf::Density::fourier : fbsdf::Density::grid));
        report(name, scene_.materials()[size_t(id)].description());
    }

    void report(const std::string &name, const std::string &what) const {
        if (lo_.verbose)
            std::fprintf(stderr, "minipt: material %-12s %s\n", name.c_str(), what.c_str());
    }

    void shape(const std::string &kind, bool light) {
        Shape s;
        s.name = kind + "@" + std::to_string(line_no_);
        Color radiance(0.0f);
        bool two_sided = false, have_material = false;
        int checker = -1, divisions = 1;
        std::string file;
        glm::mat4 xf(1.0f);
        vec3 center(0.0f), u(1, 0, 0), v(0, 0, -1), axis(0, 1, 0);
        float major = 1.0f, minor = 0.25f;
        if (kind == "mesh")
            file = path(word("an OBJ file"));
        else if (kind == "sphere")
            s.kind = Shape::Kind::Sphere;
        else if (kind != "quad" && kind != "torus")
            throw fail("light: expected quad or mesh, got '" + kind + "'");
        if (light && (kind == "sphere" || kind == "torus"))
            throw fail("light: expected quad or mesh, got '" + kind + "'");
        std::string known = "material";
        if (kind == "sphere")
            known += ", center, radius, axis";
        if (kind == "quad")
            known += ", center, u, v, checker, divisions";
        if (kind == "torus")
            known += ", center, axis, major, minor";
        if (kind == "mesh")
            known += ", scale, rotate, translate, tangent";
        if (light)
            known += ", radiance, two_sided";
        keys(kind, known, [&](const std::string &k) {
            if (k == "material") {
                s.material = material_ref(k);
                have_material = true;
            } else if (k == "center" && kind != "mesh")
                center = vector3(k);
            else if (k == "radius" && kind == "sphere")
                s.radius = positive(k);
            else if (k == "axis" && (kind == "sphere" || kind == "torus"))
                axis = direction(k);
            else if ((k == "u" || k == "v") && kind == "quad")
                (k == "u" ? u : v) = vector3(k);
            else if (k == "checker" && kind == "quad")
                checker = material_ref(k);
            else if (k == "divisions" && kind == "quad")
                divisions = integer(k, 1, 4096);
            else if (k == "major" && kind == "torus")
                major = positive(k);
            else if (k == "minor" && kind == "torus")
                minor = positive(k);
            else if (k == "scale" && kind == "mesh") {
                // one number, or three
                const float a = number(k);
                vec3 sc(a);
                if (more() && (std::isdigit(static_cast<unsigned char>(tok_[pos_][0])) ||
                               tok_[pos_][0] == '-' || tok_[pos_][0] == '.')) {
                    sc.y = number(k);
                    sc.z = number(k);
                }
                xf = glm::scale(glm::mat4(1.0f), sc) * xf;
            } else if (k == "rotate" && kind == "mesh") {
                const vec3 ax = direction(k);
                const float deg = number(k);
                xf = glm::rotate(glm::mat4(1.0f), glm::radians(deg), ax) * xf;
            } else if (k == "translate" && kind == "mesh")
                xf = glm::translate(glm::mat4(1.0f), vector3(k)) * xf;
            else if (k == "tangent" && kind == "mesh")
                s.tangent_hint = direction(k);
            else if (k == "radiance" && light)
                radiance = color(k);
            else if (k == "two_sided" && light)
                two_sided = true;
            else
                return false;
            return true;
        });
        if (!have_material && !light)
            throw fail(kind + ": missing 'material NAME'");
        if (kind == "sphere") {
            s.center = center;
            s.axis = axis;
        } else if (kind == "quad") {
            if (!(glm::length(glm::cross(u, v)) > 0.0f))
                throw fail("quad: u and v must be non-zero and not parallel");
            s.mesh = make_quad(center, u, v, divisions, checker >= 0 ? s.material : -1, checker);
        } else if (kind == "torus") {
            if (!(minor < major))
                throw fail("torus: expected minor < major");
            s.mesh = make_torus(center, axis, major, minor);
        } else {
            try {
                s.mesh = load_obj(file,
                                  [&](const std::string &m) { return scene_.find_material(m); });
            } catch (const std::exception &e) {
                throw fail(e.what());
            }
            s.mesh.transform(xf);
            s.tangent_hint = glm::mat3(xf) * s.tangent_hint;
        }
        const int id = scene_.add_shape(std::move(s));
        if (light) {
            if (is_black(radiance))
                throw fail("light: missing 'radiance R G B' (non-zero)");
            scene_.add_area_light(id, radiance, two_sided);
        }
    }

    std::string name_, base_;
    const LoadOptions &lo_;
    Scene &scene_;
    SceneSettings &st_;
    std::vector<std::string> tok_;
    size_t pos_ = 0;
    int line_no_ = 0;
};

}  // namespace

void parse_scene(const std::string &text, const std::string &name, const std::string &base_dir,
                 const LoadOptions &lo, Scene &scene, SceneSettings &settings) {
    Parser(name, base_dir, lo, scene, settings).run(text);
}

void load_scene_file(const std::string &path, const LoadOptions &lo, Scene &scene,
                     SceneSettings &settings) {
    std::ifstream in(path);
    if (!in)
        throw std::runtime_error(path + ": cannot open scene file");
    std::ostringstream ss;
    ss << in.rdbuf();
    parse_scene(ss.str(), path, std::filesystem::path(path).parent_path().string(), lo, scene,
                settings);
}

}  // namespace minipt
