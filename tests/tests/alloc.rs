//! After the first frame at a size, extraction outside the network and
//! matching make no heap allocation. A counting global allocator proves it.
//!
//! This binary holds one test function so no other test thread allocates
//! while it counts; counting is also per thread.
// The global allocator below needs `unsafe impl GlobalAlloc`; it only
// forwards to the system allocator and bumps a thread-local counter.
#![allow(unsafe_code)]
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use liftfeat::{
    Error, ExtractConfig, Extractor, Features, Image, ImageView, MatchOptions, Matcher, Matches,
    Model, ModelConfig, Precision, ResizeMode, DEFAULT_MAX_PIXELS,
};
use liftfeat_core::backend::{Backend, NetworkOutputs};
use liftfeat_core::view::GridSize;
use liftfeat_tests::{Fixture, FixtureBackend};

thread_local! {
    /// Whether this thread's allocations are being counted.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    /// Allocations (alloc, alloc_zeroed, realloc) counted on this thread.
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

fn bump() {
    // `try_with`: the thread-local may be gone during thread teardown.
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every call forwards to `System` with the same arguments; the
// counter touches only const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Number of allocations `f` makes on this thread.
fn allocations<R>(f: impl FnOnce() -> R) -> (usize, R) {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|on| on.set(true));
    let r = f();
    COUNTING.with(|on| on.set(false));
    (COUNT.with(Cell::get), r)
}

/// A backend whose inference is not counted: what remains is preprocessing
/// and post-processing.
struct Uncounted<B>(B);

impl<B: Backend<Error = Error>> Backend for Uncounted<B> {
    type Error = Error;
    fn input_size(&self) -> GridSize {
        self.0.input_size()
    }
    fn infer(&mut self, image: &[f32]) -> Result<NetworkOutputs<'_>, Error> {
        let was = COUNTING.with(|on| on.replace(false));
        let out = self.0.infer(image);
        COUNTING.with(|on| on.set(was));
        out
    }
}

/// Allocations of the second `extract_into` of `view` (the first warms up).
fn second_frame<B: Backend<Error = Error>>(
    ex: &mut Extractor<B>,
    views: [&ImageView<'_>; 2],
) -> usize {
    let mut feats = Features::new();
    ex.extract_into(views[0], &mut feats).unwrap();
    let (n, r) = allocations(|| ex.extract_into(views[1], &mut feats));
    r.unwrap();
    assert!(!feats.is_empty(), "the test frame must have keypoints");
    n
}

#[test]
fn steady_state_extraction_and_matching_allocate_nothing() {
    let (n, v) = allocations(|| Vec::<u8>::with_capacity(16));
    assert_eq!((n, v.capacity()), (1, 16), "the counter counts");
    let f = Fixture::seeded();
    let left = Image::open(f.image_path("left"), DEFAULT_MAX_PIXELS).unwrap();
    let right = Image::open(f.image_path("right"), DEFAULT_MAX_PIXELS).unwrap();
    let (l, r) = (left.view(), right.view());

    for top_k in [None, Some(f.manifest.top_k)] {
        let cfg = ExtractConfig::reference().with_top_k(top_k);
        let mut ex = Extractor::new(FixtureBackend::new(&f, "left"), cfg).unwrap();
        assert_eq!(
            second_frame(&mut ex, [&l, &l]),
            0,
            "fixture backend, top_k {top_k:?}"
        );
        let cfg = cfg.with_resize(ResizeMode::Fit);
        let mut ex = Extractor::new(FixtureBackend::new(&f, "left"), cfg).unwrap();
        // Not uniform: a uniform frame skips the network (EmptyReason::UniformImage).
        let texture = (0..40 * 30).map(|i| (i * 7 % 251) as u8).collect();
        let small = Image::from_raw(texture, 40, 30, liftfeat::PixelFormat::Gray8).unwrap();
        assert_eq!(
            second_frame(&mut ex, [&small.view(), &small.view()]),
            0,
            "resize mode, top_k {top_k:?}"
        );
    }

    let p = f.manifest.padded_size;
    let model = Model::from_path(f.model_path(), ModelConfig::new(p.height, p.width)).unwrap();
    let mut ex = Extractor::new(Uncounted(model), ExtractConfig::reference()).unwrap();
    // A different image of the same size on the second frame.
    let n = second_frame(&mut ex, [&l, &r]);
    assert_eq!(n, 0, "tract backend, everything but the network");

    let mut model = ex.into_backend().0;
    let input = f.f32("left/input").data;
    model.infer(&input).unwrap();
    let (network, out) = allocations(|| model.infer(&input).map(|_| ()));
    out.unwrap();
    eprintln!("tract network: {network} allocations per 128x160 frame (not required to be 0)");

    let mut fa = Features::new();
    let mut fb = Features::new();
    let mut ex =
        Extractor::new(FixtureBackend::new(&f, "left"), ExtractConfig::reference()).unwrap();
    ex.extract_into(&l, &mut fa).unwrap();
    let mut ex =
        Extractor::new(FixtureBackend::new(&f, "right"), ExtractConfig::reference()).unwrap();
    ex.extract_into(&r, &mut fb).unwrap();
    for precision in [Precision::F32, Precision::Int8] {
        let mut m = Matcher::new(MatchOptions::new().with_precision(precision)).unwrap();
        let mut out = Matches::new();
        m.match_into(&fa, &fb, &mut out).unwrap();
        let (n, res) = allocations(|| m.match_into(&fa, &fb, &mut out));
        res.unwrap();
        assert!(!out.is_empty());
        assert_eq!(n, 0, "matching {precision:?}");
    }
}
