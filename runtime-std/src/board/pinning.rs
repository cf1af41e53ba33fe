//! Core pinning: the calling thread and a rayon pool whose workers each stay
//! on one core. Linux and Android only (`sched_setaffinity`).

use rayon::ThreadPool;

use super::error::{format_cores, BoardError};

/// Name prefix of the pinned pool's threads (`liftfeat-pin-0`, ...; Linux keeps 15 bytes).
const THREAD_NAME: &str = "liftfeat-pin";

/// The cores this process may run on, in increasing order.
///
/// # Errors
/// [`BoardError::Pinning`] if the operating system does not say, and
/// [`BoardError::PinningUnsupported`] outside Linux and Android.
pub fn available_cores() -> Result<Vec<usize>, BoardError> {
    os::available_cores()
}

/// Restricts the calling thread to `cores` (it may run on any of them); an
/// empty slice leaves it as it is.
///
/// # Errors
/// [`BoardError::CoreUnavailable`] for a core this process may not use,
/// [`BoardError::Pinning`] if the operating system refuses,
/// [`BoardError::PinningUnsupported`] outside Linux and Android.
pub fn pin_current_thread(cores: &[usize]) -> Result<(), BoardError> {
    if cores.is_empty() {
        return Ok(());
    }
    check_available(cores)?;
    os::pin(cores)
}

/// A pool of `threads` workers; with `cores`, worker `i` is pinned to
/// `cores[i % cores.len()]` before the pool is handed out.
///
/// # Errors
/// [`BoardError::ThreadPool`] if the threads cannot be started, otherwise as
/// [`pin_current_thread`].
pub fn pinned_pool(threads: usize, cores: &[usize]) -> Result<ThreadPool, BoardError> {
    let threads = threads.max(1);
    if !cores.is_empty() {
        check_available(cores)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("{THREAD_NAME}-{i}"))
        .build()
        .map_err(|e| BoardError::ThreadPool {
            threads,
            reason: e.to_string(),
        })?;
    if !cores.is_empty() {
        // broadcast runs the closure once on every worker and waits for all.
        let results = pool.broadcast(|ctx| os::pin(&[cores[ctx.index() % cores.len()]]));
        results.into_iter().collect::<Result<Vec<()>, _>>()?;
    }
    Ok(pool)
}

/// Fails on the first core of `cores` this process may not run on.
fn check_available(cores: &[usize]) -> Result<(), BoardError> {
    let available = available_cores()?;
    match cores.iter().find(|c| !available.contains(c)) {
        Some(&core) => Err(BoardError::CoreUnavailable {
            core,
            available: format_cores(&available),
        }),
        None => Ok(()),
    }
}

#[cfg(any(target_os = "linux", target_os = "android"))]
mod os {
    use nix::sched::{sched_getaffinity, sched_setaffinity, CpuSet};
    use nix::unistd::Pid;

    use super::super::error::{format_cores, BoardError};

    /// Pid 0: the calling thread.
    fn this_thread() -> Pid {
        Pid::from_raw(0)
    }

    fn refused(cores: &[usize], e: nix::Error) -> BoardError {
        BoardError::Pinning {
            cores: format_cores(cores),
            reason: e.to_string(),
        }
    }

    pub(super) fn available_cores() -> Result<Vec<usize>, BoardError> {
        let set = sched_getaffinity(this_thread()).map_err(|e| refused(&[], e))?;
        Ok((0..CpuSet::count())
            .filter(|&c| set.is_set(c).unwrap_or(false))
            .collect())
    }

    pub(super) fn pin(cores: &[usize]) -> Result<(), BoardError> {
        let mut set = CpuSet::new();
        for &c in cores {
            set.set(c).map_err(|e| refused(cores, e))?;
        }
        sched_setaffinity(this_thread(), &set).map_err(|e| refused(cores, e))
    }
}

#[cfg(not(any(target_os = "linux", target_os = "android")))]
mod os {
    use super::super::error::{format_cores, BoardError};

    pub(super) fn available_cores() -> Result<Vec<usize>, BoardError> {
        Err(BoardError::PinningUnsupported {
            cores: format_cores(&[]),
        })
    }

    pub(super) fn pin(cores: &[usize]) -> Result<(), BoardError> {
        Err(BoardError::PinningUnsupported {
            cores: format_cores(cores),
        })
    }
}

#[cfg(test)]
#[cfg(any(target_os = "linux", target_os = "android"))]
mod tests {
    use super::*;

    /// The cores the calling thread is allowed on right now.
    fn affinity() -> Vec<usize> {
        available_cores().unwrap()
    }

    #[test]
    fn pool_workers_each_run_on_their_core() {
        let available = affinity();
        let first = available[0];
        let pool = pinned_pool(2, &[first]).unwrap();
        let seen = pool.broadcast(|_| affinity());
        assert_eq!(seen, vec![vec![first], vec![first]]);
        // The caller's own affinity is untouched.
        assert_eq!(affinity(), available);
    }

    #[test]
    fn the_calling_thread_is_restricted_to_the_set() {
        let core = affinity()[0];
        let seen = std::thread::spawn(move || {
            pin_current_thread(&[core]).unwrap();
            affinity()
        })
        .join()
        .unwrap();
        assert_eq!(seen, vec![core]);
    }

    #[test]
    fn an_unavailable_core_is_an_error_listing_the_available_ones() {
        let missing = parse_max() + 1;
        match pinned_pool(1, &[missing]) {
            Err(BoardError::CoreUnavailable { core, available }) => {
                assert_eq!(core, missing);
                assert_eq!(available, format_cores(&affinity()));
            }
            other => panic!("expected CoreUnavailable, got {other:?}"),
        }
        assert!(pin_current_thread(&[missing]).is_err());
    }

    #[test]
    fn no_cores_means_no_pinning() {
        let before = affinity();
        pin_current_thread(&[]).unwrap();
        let pool = pinned_pool(1, &[]).unwrap();
        assert_eq!(pool.broadcast(|_| affinity()), vec![before.clone()]);
        assert_eq!(affinity(), before);
    }

    /// The highest available core.
    fn parse_max() -> usize {
        *affinity().last().unwrap()
    }
}
