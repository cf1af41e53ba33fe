//! Where keypoints go: all of them in order (parity), or the k best (top-k,
//! a bounded heap inside the output slice).

use crate::Keypoint;
use core::cmp::Ordering;

/// Receives keypoints in row-major order.
pub(super) trait Sink {
    /// Offers one keypoint.
    fn push(&mut self, kp: Keypoint);
}

/// Parity mode: writes in arrival order and counts what does not fit.
pub(super) struct AllSink<'o> {
    out: &'o mut [Keypoint],
    /// Keypoints offered so far, written or not.
    pub(super) count: usize,
}

impl<'o> AllSink<'o> {
    pub(super) fn new(out: &'o mut [Keypoint]) -> Self {
        Self { out, count: 0 }
    }
}

impl Sink for AllSink<'_> {
    #[inline]
    fn push(&mut self, kp: Keypoint) {
        if let Some(slot) = self.out.get_mut(self.count) {
            *slot = kp;
        }
        self.count += 1;
    }
}

/// Rank order: higher score first, then smaller row-major index (y, then
/// x). Scores are finite and positive and two keypoints never share a
/// peak pixel; refined positions stay within half a pixel of their peaks,
/// so only two level neighbours refined onto the same point compare equal,
/// and those are identical keypoints.
#[inline]
fn ranking(a: &Keypoint, b: &Keypoint) -> Ordering {
    b.score
        .total_cmp(&a.score)
        .then(a.y.total_cmp(&b.y))
        .then(a.x.total_cmp(&b.x))
}

/// `a` ranks before `b`.
#[inline]
fn better(a: &Keypoint, b: &Keypoint) -> bool {
    ranking(a, b) == Ordering::Less
}

/// Top-k mode: appends until `out` is full, then keeps a heap over it whose
/// root is the worst kept keypoint.
pub(super) struct TopKSink<'o> {
    heap: &'o mut [Keypoint],
    len: usize,
}

impl<'o> TopKSink<'o> {
    /// `out` must hold exactly `k` slots.
    pub(super) fn new(out: &'o mut [Keypoint]) -> Self {
        Self { heap: out, len: 0 }
    }

    /// Restores the heap below `i` within `heap[..len]`.
    fn sift_down(heap: &mut [Keypoint], mut i: usize, len: usize) {
        loop {
            let left = 2 * i + 1;
            if left >= len {
                return;
            }
            let right = left + 1;
            let worst = if right < len && better(&heap[left], &heap[right]) {
                right
            } else {
                left
            };
            if !better(&heap[i], &heap[worst]) {
                return;
            }
            heap.swap(i, worst);
            i = worst;
        }
    }

    /// Sorts the kept keypoints best first and returns how many there are.
    pub(super) fn finish(self) -> usize {
        self.heap[..self.len].sort_unstable_by(ranking);
        self.len
    }
}

impl Sink for TopKSink<'_> {
    #[inline]
    fn push(&mut self, kp: Keypoint) {
        let k = self.heap.len();
        if self.len < k {
            self.heap[self.len] = kp;
            self.len += 1;
            if self.len == k {
                for i in (0..k / 2).rev() {
                    Self::sift_down(self.heap, i, k);
                }
            }
        } else if let Some(root) = self.heap.first_mut() {
            if better(&kp, root) {
                *root = kp;
                Self::sift_down(self.heap, 0, k);
            }
        }
    }
}
