#include "render.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <numeric>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace minipt {

namespace {

// MIS weight of a contribution found by `pdf_this`'s strategy.
float mis_weight(Strategy s, bool this_is_light, float pdf_this, float pdf_other) {
    switch (s) {
    case Strategy::Bsdf: return this_is_light ? 0.0f : 1.0f;
    case Strategy::Light: return this_is_light ? 1.0f : 0.0f;
    case Strategy::Mis: break;
    }
    return power_heuristic(pdf_this, pdf_other);
}

}  // namespace

Color trace_path(const Scene &scene, vec3 ro, vec3 rd, Rng &rng, const RenderOptions &opt,
                 uint64_t &rays) {
    Color L(0.0f), beta(1.0f);
    float prev_pdf = 0.0f;
    const float eps = scene.ray_epsilon();
    for (int depth = 0;; ++depth) {
        Hit h;
        ++rays;
        if (!scene.intersect(ro, rd, kInf, &h)) {
            if (scene.environment()) {
                const float w =
                    depth == 0 ? 1.0f
                               : mis_weight(opt.strategy, false, prev_pdf, scene.env_pdf(rd));
                L += beta * scene.env_radiance(rd) * w;
            }
            break;
        }
        if (h.light >= 0) {
            const Color Le = scene.emitted(h, -rd);
            if (!is_black(Le)) {
                const float cos_l = glm::dot(h.ng, -rd);
                const float w = depth == 0 ? 1.0f
                                           : mis_weight(opt.strategy, false, prev_pdf,
                                                        scene.area_light_pdf(h.light, h.t, cos_l));
                L += beta * Le * w;
            }
        }
        const Material *m = scene.material(h.material);
        if (!m || depth >= opt.max_depth)
            break;

        // Shading frame. wi points back along the path. Opaque materials are
        // two-sided: the frame turns to the side the path arrives from.
        Frame f = Frame::from_normal_tangent(h.ns, h.tangent);
        vec3 ng = h.ng;
        if (!m->transmissive() && glm::dot(rd, ng) > 0.0f) {
            f = f.flipped();
            ng = -ng;
        }
        const vec3 wi = f.to_local(-rd);
        // A shading normal can put wi on the other side than the geometry
        // does; such a vertex cannot be shaded consistently.
        if (!(wi.z * glm::dot(-rd, ng) > 0.0f))
            break;

        if (opt.strategy != Strategy::Bsdf && scene.has_lights()) {
            const float u0 = rng.next(), u1 = rng.next(), u2 = rng.next();
            const LightSample ls = scene.sample_light(h.p, u0, u1, u2);
            if (ls.pdf > 0.0f && !is_black(ls.radiance)) {
                const vec3 wo = f.to_local(ls.dir);
                if (wo.z * glm::dot(ls.dir, ng) > 0.0f) {
                    const MaterialEval ev = m->eval_pdf(wi, wo);
                    if (!is_black(ev.value)) {
                        const vec3 o = offset_origin(h.p, ng, ls.dir, eps);
                        const float tmax = ls.dist < kInf ? ls.dist * (1.0f - 1e-4f) - eps : kInf;
                        ++rays;
                        if (!scene.occluded(o, ls.dir, tmax)) {
                            const float w = mis_weight(opt.strategy, true, ls.pdf, ev.pdf);
                            L += beta * ev.value * ls.radiance * (w / ls.pdf);
                        }
                    }
                }
            }
        } else {
            rng.next();  // keep the random sequence the same shape in every mode
            rng.next();
            rng.next();
        }

        const float u1 = rng.next(), u2 = rng.next();
        const MaterialSample s = m->sample(wi, u1, u2);
        if (!s.valid)
            break;
        const vec3 dir = glm::normalize(f.to_world(s.wo));
        if (!(s.wo.z * glm::dot(dir, ng) > 0.0f))
            break;
        beta *= s.weight;
        prev_pdf = s.pdf;
        if (!is_finite(beta) || is_black(beta))
            break;
        ro = offset_origin(h.p, ng, dir, eps);
        rd = dir;
        if (depth + 1 >= opt.rr_depth) {
            // Survive with the throughput's largest component, at most 0.95.
            const float q = std::min(0.95f, max_component(beta));
            if (rng.next() >= q)
                break;
            beta /= q;
        }
    }
    return L;
}

RenderResult render(const Scene &scene, const RenderOptions &opt) {
    RenderResult res;
    const int W = opt.width, H = opt.height, spp = std::max(1, opt.spp);
    res.image.width = W;
    res.image.height = H;
    res.image.pixels.assign(size_t(W) * size_t(H), Color(0.0f));
    if (opt.keep_variance) {
        res.variance.width = W;
        res.variance.height = H;
        res.variance.pixels.assign(size_t(W) * size_t(H), Color(0.0f));
    }
    constexpr int kTile = 16;
    const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
    const int tiles = tiles_x * tiles_y;
    int threads = opt.threads > 0 ? opt.threads : int(std::thread::hardware_concurrency());
    threads = std::max(1, std::min(threads, tiles));
    const float aspect = float(W) / float(H);

    // Tiles in a fixed shuffled order, so that the fraction done tracks the
    // work done (the sky rows at the top are cheap) and the ETA holds. The
    // image does not depend on the order: each pixel has its own stream.
    std::vector<int> order(static_cast<size_t>(tiles));
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), std::mt19937(12345));
    std::atomic<int> next_tile{0}, tiles_done{0};
    std::atomic<uint64_t> rays_total{0};
    std::atomic<uint64_t> nonfinite_total{0};
    auto worker = [&] {
        uint64_t rays = 0, nonfinite = 0;
        for (;;) {
            const int k = next_tile.fetch_add(1);
            if (k >= tiles)
                break;
            const int t = order[size_t(k)];
            const int x0 = (t % tiles_x) * kTile, y0 = (t / tiles_x) * kTile;
            for (int y = y0; y < std::min(H, y0 + kTile); ++y)
                for (int x = x0; x < std::min(W, x0 + kTile); ++x) {
                    const uint64_t pixel = uint64_t(y) * uint64_t(W) + uint64_t(x);
                    Rng rng(mix64(opt.seed * 0x9E3779B97F4A7C15ull + pixel), pixel);
                    glm::dvec3 sum(0.0), sum2(0.0);
                    for (int s = 0; s < spp; ++s) {
                        const float fx = (float(x) + rng.next()) / float(W);
                        const float fy = (float(y) + rng.next()) / float(H);
                        const vec3 d = scene.camera.direction(fx, fy, aspect);
                        Color c = trace_path(scene, scene.camera.position, d, rng, opt, rays);
                        if (!is_finite(c)) {
                            ++nonfinite;  // counted (a test requires none), never stored
                            c = Color(0.0f);
                        }
                        if (opt.clamp > 0.0f && max_component(c) > opt.clamp)
                            c *= opt.clamp / max_component(c);
                        sum += glm::dvec3(c);
                        sum2 += glm::dvec3(c) * glm::dvec3(c);
                    }
                    const glm::dvec3 mean = sum / double(spp);
                    res.image.at(x, y) = Color(mean);
                    if (opt.keep_variance && spp > 1)
                        res.variance.at(x, y) = Color(glm::max(
                            (sum2 / double(spp) - mean * mean) / double(spp - 1), glm::dvec3(0.0)));
                }
            tiles_done.fetch_add(1);
        }
        rays_total.fetch_add(rays);
        nonfinite_total.fetch_add(nonfinite);
    };

    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::thread> pool;
    for (int k = 0; k < threads; ++k) pool.emplace_back(worker);
    auto elapsed = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    // On a terminal the bar is redrawn in place; into a file or pipe, one
    // line per 10 % so that logs stay short.
    const bool tty = isatty(fileno(stderr)) != 0;
    int last_decile = 0;
    if (opt.progress) {
        while (tiles_done.load() < tiles) {
            std::this_thread::sleep_for(std::chrono::milliseconds(250));
            const int done = tiles_done.load();
            const double e = elapsed(), frac = double(done) / double(tiles);
            if (!tty) {
                const int decile = int(frac * 10.0);
                if (decile > last_decile && decile < 10) {
                    last_decile = decile;
                    std::fprintf(stderr, "minipt: %3d%%  %6.1f s  ETA %6.1f s\n", decile * 10, e,
                                 e * (1.0 - frac) / frac);
                }
                continue;
            }
            char bar[41];
            const int filled = int(frac * 40.0);
            for (int k = 0; k < 40; ++k) bar[k] = k < filled ? '=' : (k == filled ? '>' : ' ');
            bar[40] = 0;
            if (done > 0)
                std::fprintf(stderr, "\rminipt [%s] %3d%%  %6.1f s  ETA %6.1f s ", bar,
                             int(100.0 * frac), e, e * (1.0 - frac) / frac);
            else
                std::fprintf(stderr, "\rminipt [%s] %3d%%  %6.1f s  ETA    ?     ", bar, 0, e);
            std::fflush(stderr);
        }
    }
    for (std::thread &t : pool) t.join();
    res.stats.seconds = elapsed();
    res.stats.samples = uint64_t(W) * uint64_t(H) * uint64_t(spp);
    res.stats.rays = rays_total.load();
    res.stats.nonfinite = nonfinite_total.load();
    if (opt.progress)
        std::fprintf(stderr, "%sminipt [%s] 100%%  %6.1f s             \n", tty ? "\r" : "",
                     std::string(40, '=').c_str(), res.stats.seconds);
    return res;
}

}  // namespace minipt
