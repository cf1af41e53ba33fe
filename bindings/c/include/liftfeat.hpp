// C++17 RAII wrapper of liftfeat's C API (liftfeat.h): handles free
// themselves, failures throw liftfeat::Error with the library's message.
//
//   liftfeat::Extractor extractor;                    // embedded model, defaults
//   liftfeat::Features a = extractor.extract_file("a.png");
//   liftfeat::Features b = extractor.extract_gray(img.data, img.cols, img.rows, img.step);
//   std::vector<LiftfeatMatch> m = liftfeat::match(a, b);
#ifndef LIFTFEAT_HPP
#define LIFTFEAT_HPP

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "liftfeat.h"

namespace liftfeat {

/// A failed call: the status and the library's message.
class Error : public std::runtime_error {
public:
    Error(LiftfeatStatus status, const std::string &what)
        : std::runtime_error(what + ": " + liftfeat_last_error()), status_(status) {}
    /// The status the C call returned.
    LiftfeatStatus status() const noexcept { return status_; }

private:
    LiftfeatStatus status_;
};

namespace detail {
inline void check(LiftfeatStatus s, const char *what) {
    if (s != LIFTFEAT_STATUS_OK) throw Error(s, what);
}
struct FeaturesFree {
    void operator()(LiftfeatFeatures *f) const noexcept { liftfeat_features_free(f); }
};
struct ExtractorFree {
    void operator()(LiftfeatExtractor *e) const noexcept { liftfeat_extractor_free(e); }
};
}  // namespace detail

/// Keypoints, descriptors and normals of one image (move-only).
class Features {
public:
    explicit Features(LiftfeatFeatures *raw) : raw_(raw) {}
    /// Number of keypoints.
    std::size_t size() const {
        std::size_t n = 0;
        detail::check(liftfeat_features_len(raw_.get(), &n), "liftfeat_features_len");
        return n;
    }
    /// Keypoints in pixels, best first in top-k mode.
    std::vector<LiftfeatKeypoint> keypoints() const {
        std::vector<LiftfeatKeypoint> out(size());
        std::size_t written = 0;
        detail::check(liftfeat_features_keypoints(raw_.get(), out.data(), out.size(), &written),
                      "liftfeat_features_keypoints");
        return out;
    }
    /// Unit descriptors, LIFTFEAT_DESCRIPTOR_DIM floats per keypoint.
    std::vector<float> descriptors() const {
        std::vector<float> out(size() * LIFTFEAT_DESCRIPTOR_DIM);
        std::size_t written = 0;
        detail::check(liftfeat_features_descriptors(raw_.get(), out.data(), out.size(), &written),
                      "liftfeat_features_descriptors");
        return out;
    }
    /// Unit normals, LIFTFEAT_NORMAL_DIM floats per keypoint.
    std::vector<float> normals() const {
        std::vector<float> out(size() * LIFTFEAT_NORMAL_DIM);
        std::size_t written = 0;
        detail::check(liftfeat_features_normals(raw_.get(), out.data(), out.size(), &written),
                      "liftfeat_features_normals");
        return out;
    }
    /// The C handle, still owned by this object.
    const LiftfeatFeatures *get() const noexcept { return raw_.get(); }

private:
    std::unique_ptr<LiftfeatFeatures, detail::FeaturesFree> raw_;
};

/// A LiftFeat extractor (move-only; one thread at a time).
class Extractor {
public:
    /// The embedded model with the default options.
    Extractor() : Extractor(liftfeat_extractor_options_default()) {}
    /// Explicit options (start from liftfeat_extractor_options_default()).
    explicit Extractor(const LiftfeatExtractorOptions &options) {
        LiftfeatExtractor *raw = nullptr;
        detail::check(liftfeat_extractor_new(&options, &raw), "liftfeat_extractor_new");
        raw_.reset(raw);
    }
    /// Features of 8-bit gray pixels with a row stride in bytes (a cv::Mat
    /// of type CV_8UC1: data, cols, rows, step).
    Features extract_gray(const std::uint8_t *pixels, std::size_t width, std::size_t height,
                          std::size_t stride) {
        LiftfeatFeatures *f = nullptr;
        detail::check(liftfeat_extract_gray(raw_.get(), pixels, width, height, stride, &f),
                      "liftfeat_extract_gray");
        return Features(f);
    }
    /// Features of an image file (PNG, JPEG, PNM).
    Features extract_file(const std::string &path) {
        LiftfeatFeatures *f = nullptr;
        detail::check(liftfeat_extract_file(raw_.get(), path.c_str(), &f), "liftfeat_extract_file");
        return Features(f);
    }

private:
    std::unique_ptr<LiftfeatExtractor, detail::ExtractorFree> raw_;
};

/// Mutual nearest-neighbour matches of a against b.
inline std::vector<LiftfeatMatch> match(const Features &a, const Features &b,
                                        const LiftfeatMatchOptions &options =
                                            liftfeat_match_options_default()) {
    std::vector<LiftfeatMatch> out(std::min(a.size(), b.size()));
    std::size_t count = 0;
    detail::check(liftfeat_match(a.get(), b.get(), &options, out.data(), out.size(), &count),
                  "liftfeat_match");
    out.resize(count);
    return out;
}

/// A robust homography (row-major) from matches, and its inlier mask.
struct Homography {
    double h[9];
    std::vector<std::uint8_t> inliers;
    std::size_t inlier_count;
};

/// Estimates the homography mapping a's image onto b's.
inline Homography estimate_homography(const Features &a, const Features &b,
                                      const std::vector<LiftfeatMatch> &matches) {
    Homography out{};
    out.inliers.resize(matches.size());
    detail::check(liftfeat_estimate_homography(a.get(), b.get(), matches.data(), matches.size(),
                                               out.h, out.inliers.data(), &out.inlier_count),
                  "liftfeat_estimate_homography");
    return out;
}

}  // namespace liftfeat

#endif  // LIFTFEAT_HPP
