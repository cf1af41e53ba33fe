/* Matches two images with liftfeat's C API and prints the match count.
 *
 *   cc match.c -I../include -L<dir of libliftfeat_c.a> -lliftfeat_c -lpthread -ldl -lm -o match
 *   ./match left.png right.png
 */
#include <stdio.h>
#include <stdlib.h>

#include "liftfeat.h"

/* Prints the last error after a failed call and returns 1. */
static int fail(const char *what, LiftfeatStatus status) {
    fprintf(stderr, "%s failed (status %d): %s\n", what, (int)status, liftfeat_last_error());
    return 1;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: %s IMAGE_A IMAGE_B\n", argv[0]);
        return 2;
    }
    LiftfeatExtractorOptions options = liftfeat_extractor_options_default();
    LiftfeatExtractor *extractor = NULL;
    LiftfeatStatus s = liftfeat_extractor_new(&options, &extractor);
    if (s != LIFTFEAT_STATUS_OK) return fail("liftfeat_extractor_new", s);

    LiftfeatFeatures *a = NULL, *b = NULL;
    s = liftfeat_extract_file(extractor, argv[1], &a);
    if (s != LIFTFEAT_STATUS_OK) return fail("liftfeat_extract_file (first image)", s);
    s = liftfeat_extract_file(extractor, argv[2], &b);
    if (s != LIFTFEAT_STATUS_OK) return fail("liftfeat_extract_file (second image)", s);

    size_t na = 0, nb = 0;
    liftfeat_features_len(a, &na);
    liftfeat_features_len(b, &nb);
    printf("keypoints: %zu %zu\n", na, nb);

    /* Mutual nearest neighbours never exceed the smaller set. */
    size_t capacity = na < nb ? na : nb;
    LiftfeatMatch *matches = calloc(capacity ? capacity : 1, sizeof *matches);
    size_t count = 0;
    s = liftfeat_match(a, b, NULL, matches, capacity, &count);
    if (s != LIFTFEAT_STATUS_OK) return fail("liftfeat_match", s);
    printf("matches: %zu\n", count);

    double h[9];
    size_t inliers = 0;
    s = liftfeat_estimate_homography(a, b, matches, count, h, NULL, &inliers);
    if (s == LIFTFEAT_STATUS_OK) {
        printf("homography inliers: %zu of %zu\n", inliers, count);
    } else {
        printf("no homography: %s\n", liftfeat_last_error());
    }

    free(matches);
    liftfeat_features_free(a);
    liftfeat_features_free(b);
    liftfeat_extractor_free(extractor);
    return 0;
}
