// Matches two images with the C++ wrapper of liftfeat and prints the count.
#include <cstdio>
#include <exception>

#include "liftfeat.hpp"

int main(int argc, char **argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s IMAGE_A IMAGE_B\n", argv[0]);
        return 2;
    }
    try {
        liftfeat::Extractor extractor;
        liftfeat::Features a = extractor.extract_file(argv[1]);
        liftfeat::Features b = extractor.extract_file(argv[2]);
        std::vector<LiftfeatMatch> m = liftfeat::match(a, b);
        std::printf("c++ matches: %zu\n", m.size());
    } catch (const std::exception &e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
    return 0;
}
