//! A value the workers of one phase share, such as a raw pointer into a
//! buffer they read, or write disjoint parts of.
#![allow(unsafe_code)]

/// `T` made shareable across the workers of one phase; each user states,
/// where it makes one, what the workers do through it.
#[derive(Clone, Copy)]
pub(crate) struct Shared<T: Copy>(pub T);

// SAFETY: a `Shared` is made only around pointers whose workers read the
// buffer or write disjoint parts of it (see each use), and the buffers
// outlive the scoped threads.
unsafe impl<T: Copy> Sync for Shared<T> {}

impl<T: Copy> Shared<T> {
    /// The value (a method, so that closures capture the whole `Shared`).
    pub fn get(self) -> T {
        self.0
    }
}
