//! A reference-counted cell whose small values live in a fixed, process-wide slot pool
//! instead of the heap: the per-sample shared state iceoryx2 creates on every loan
//! (`ArcSyncPolicy::new`) then costs a bitmap claim and release, never a `malloc`.
//!
//! It has the semantics of iceoryx2's single-threaded policy (`Rc`): not `Send`, not
//! `Sync`, a plain (non-atomic) count. Values larger than [`SLOT_BYTES`] or aligned to
//! more than [`SLOT_ALIGN`] (the publisher's and subscriber's own shared state, created
//! once at construction), and any value when all [`SLOTS`] are taken, go to the heap;
//! [`heap_fallbacks`] counts how often that happened.
//!
//! The pool is claimed lock-free (one `fetch_or` on a 64-bit word), so a claim takes a
//! bounded number of steps and never blocks.

use core::cell::{Cell, UnsafeCell};
use core::fmt::Debug;
use core::marker::PhantomData;
use core::mem::MaybeUninit;
use core::ops::Deref;
use core::ptr::NonNull;
use core::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::alloc::{Layout, alloc, dealloc};

use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_cal::arc_sync_policy::{ArcSyncPolicy, ArcSyncPolicyCreationError, LockGuard};

/// Bytes of one slot (count included).
pub const SLOT_BYTES: usize = 128;
/// Alignment of every slot (bytes).
pub const SLOT_ALIGN: usize = 16;
/// Number of slots of the process.
pub const SLOTS: usize = 512;
const WORDS: usize = SLOTS / 64;

#[repr(C, align(16))]
struct Slot(UnsafeCell<MaybeUninit<[u8; SLOT_BYTES]>>);

struct Pool {
    slots: [Slot; SLOTS],
    used: [AtomicU64; WORDS],
}

// SAFETY: a slot is only touched by the holder of its bit in `used`, which is claimed and
// released atomically.
unsafe impl Sync for Pool {}

static POOL: Pool = Pool {
    slots: [const { Slot(UnsafeCell::new(MaybeUninit::uninit())) }; SLOTS],
    used: [const { AtomicU64::new(0) }; WORDS],
};
static HEAP_FALLBACKS: AtomicUsize = AtomicUsize::new(0);

/// Values that could not use the pool (too large, over-aligned, or pool full) so far.
pub fn heap_fallbacks() -> usize {
    HEAP_FALLBACKS.load(Ordering::Relaxed)
}

/// Slots in use now (the bits set in the claim bitmap).
pub fn slots_in_use() -> usize {
    POOL.used
        .iter()
        .map(|w| w.load(Ordering::Relaxed).count_ones() as usize)
        .sum()
}

fn claim() -> Option<*mut u8> {
    for (w, word) in POOL.used.iter().enumerate() {
        let mut cur = word.load(Ordering::Relaxed);
        while cur != u64::MAX {
            let bit = (!cur).trailing_zeros() as usize;
            let prev = word.fetch_or(1 << bit, Ordering::Acquire);
            if prev & (1 << bit) == 0 {
                return Some(POOL.slots[w * 64 + bit].0.get().cast());
            }
            cur = prev | (1 << bit);
        }
    }
    None
}

/// The slot index of `p`, if `p` points into the pool.
fn slot_of(p: *const u8) -> Option<usize> {
    let base = POOL.slots.as_ptr() as usize;
    let off = (p as usize).checked_sub(base)?;
    (off < SLOTS * core::mem::size_of::<Slot>()).then(|| off / core::mem::size_of::<Slot>())
}

fn release(p: *mut u8, layout: Layout) {
    match slot_of(p) {
        Some(i) => {
            POOL.used[i / 64].fetch_and(!(1u64 << (i % 64)), Ordering::Release);
        }
        // SAFETY: not a pool pointer, so it came from `alloc(layout)` in `PooledRc::new`.
        None => unsafe { dealloc(p, layout) },
    }
}

struct Inner<T> {
    count: Cell<usize>,
    value: T,
}

/// A single-threaded reference-counted value in the slot pool (or, when it does not fit,
/// on the heap).
pub struct PooledRc<T: Send + Debug + Abandonable> {
    ptr: NonNull<Inner<T>>,
    _not_send: PhantomData<std::rc::Rc<T>>,
}

impl<T: Send + Debug + Abandonable> PooledRc<T> {
    fn inner(&self) -> &Inner<T> {
        // SAFETY: `ptr` is valid while any clone lives (count >= 1).
        unsafe { self.ptr.as_ref() }
    }

    /// Number of clones alive.
    pub fn count(&self) -> usize {
        self.inner().count.get()
    }

    /// Whether the value lives in the pool (not on the heap).
    pub fn is_pooled(&self) -> bool {
        slot_of(self.ptr.as_ptr().cast()).is_some()
    }

    /// Drops one reference without dropping the value when it is the last (the value was
    /// abandoned in place); frees the memory then.
    fn release_ref(&mut self, drop_value: bool) {
        let c = self.inner().count.get();
        if c > 1 {
            self.inner().count.set(c - 1);
            return;
        }
        let p = self.ptr.as_ptr();
        if drop_value {
            // SAFETY: last reference: nobody else sees the value.
            unsafe { core::ptr::drop_in_place(core::ptr::addr_of_mut!((*p).value)) };
        }
        release(p.cast(), Layout::new::<Inner<T>>());
    }
}

impl<T: Send + Debug + Abandonable> Clone for PooledRc<T> {
    fn clone(&self) -> Self {
        let c = self.inner().count.get();
        self.inner().count.set(c + 1);
        Self {
            ptr: self.ptr,
            _not_send: PhantomData,
        }
    }
}

impl<T: Send + Debug + Abandonable> Drop for PooledRc<T> {
    fn drop(&mut self) {
        self.release_ref(true);
    }
}

impl<T: Send + Debug + Abandonable> Debug for PooledRc<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("PooledRc")
            .field("value", &self.inner().value)
            .field("count", &self.count())
            .finish()
    }
}

impl<T: Send + Debug + Abandonable> Abandonable for PooledRc<T> {
    unsafe fn abandon_in_place(mut this: NonNull<Self>) {
        // SAFETY: the caller hands over a valid PooledRc it will not use again.
        let this = unsafe { this.as_mut() };
        if this.count() == 1 {
            let v = unsafe {
                NonNull::new_unchecked(core::ptr::addr_of_mut!((*this.ptr.as_ptr()).value))
            };
            unsafe { T::abandon_in_place(v) };
            this.release_ref(false);
        } else {
            this.release_ref(true);
        }
    }
}

/// Access to the value of a [`PooledRc`].
pub struct Guard<'parent, T: Send + Debug + Abandonable> {
    rc: &'parent PooledRc<T>,
}

impl<T: Send + Debug + Abandonable> Deref for Guard<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.rc.inner().value
    }
}

impl<'parent, T: Send + Debug + Abandonable> LockGuard<'parent, T> for Guard<'parent, T> {}

impl<T: Send + Debug + Abandonable> ArcSyncPolicy<T> for PooledRc<T> {
    type LockGuard<'parent>
        = Guard<'parent, T>
    where
        Self: 'parent,
        T: 'parent;

    fn new(value: T) -> Result<Self, ArcSyncPolicyCreationError> {
        let layout = Layout::new::<Inner<T>>();
        let fits = layout.size() <= SLOT_BYTES && layout.align() <= SLOT_ALIGN;
        let mem = match fits.then(claim).flatten() {
            Some(p) => p,
            None => {
                HEAP_FALLBACKS.fetch_add(1, Ordering::Relaxed);
                // SAFETY: `Inner<T>` has a non-zero size (it holds the count).
                let p = unsafe { alloc(layout) };
                if p.is_null() {
                    return Err(ArcSyncPolicyCreationError::InsufficientResources);
                }
                p
            }
        };
        let p = mem.cast::<Inner<T>>();
        // SAFETY: `p` is fresh memory of `layout` (a claimed slot is big and aligned enough).
        unsafe {
            p.write(Inner {
                count: Cell::new(1),
                value,
            })
        };
        Ok(Self {
            // SAFETY: `p` is non-null (checked above or a pool address).
            ptr: unsafe { NonNull::new_unchecked(p) },
            _not_send: PhantomData,
        })
    }

    fn lock(&self) -> Guard<'_, T> {
        Guard { rc: self }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::rc::Rc;

    #[derive(Debug)]
    struct Tracked(Rc<Cell<i32>>, [u64; 4]);
    impl Drop for Tracked {
        fn drop(&mut self) {
            self.0.set(self.0.get() + 1);
        }
    }
    // SAFETY (test only): never crosses threads.
    unsafe impl Send for Tracked {}
    impl Abandonable for Tracked {
        unsafe fn abandon_in_place(_this: NonNull<Self>) {}
    }

    #[derive(Debug)]
    struct Big([u8; 512]);
    impl Abandonable for Big {
        unsafe fn abandon_in_place(_this: NonNull<Self>) {}
    }

    #[test]
    fn small_values_are_pooled_dropped_once_and_their_slot_freed() {
        let drops = Rc::new(Cell::new(0));
        let a = PooledRc::new(Tracked(drops.clone(), [7; 4])).unwrap();
        assert!(a.is_pooled());
        let b = a.clone();
        assert_eq!(a.count(), 2);
        assert_eq!(b.lock().1, [7; 4]);
        drop(a);
        assert_eq!(drops.get(), 0, "value dropped while a clone lives");
        drop(b);
        assert_eq!(drops.get(), 1, "value dropped exactly once");
    }

    #[test]
    fn large_values_fall_back_to_the_heap() {
        let before = heap_fallbacks();
        let a = PooledRc::new(Big([3; 512])).unwrap();
        assert!(!a.is_pooled());
        assert_eq!(a.lock().0[511], 3);
        assert!(heap_fallbacks() > before);
    }

    #[test]
    fn an_exhausted_pool_falls_back_and_recovers() {
        let drops = Rc::new(Cell::new(0));
        let held: Vec<_> = (0..SLOTS + 8)
            .map(|_| PooledRc::new(Tracked(drops.clone(), [0; 4])).unwrap())
            .collect();
        assert!(
            held.iter().any(|r| !r.is_pooled()),
            "more values than slots"
        );
        let n = held.len() as i32;
        drop(held);
        assert_eq!(drops.get(), n);
        let again = PooledRc::new(Tracked(drops.clone(), [0; 4])).unwrap();
        assert!(again.is_pooled(), "slots come back after release");
    }

    #[test]
    fn abandoning_the_last_reference_does_not_drop_the_value() {
        let drops = Rc::new(Cell::new(0));
        let a = PooledRc::new(Tracked(drops.clone(), [0; 4])).unwrap();
        let b = a.clone();
        b.abandon();
        assert_eq!(drops.get(), 0);
        a.abandon();
        assert_eq!(drops.get(), 0, "abandon skips the destructor");
    }
}
