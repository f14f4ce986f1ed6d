//! Reading numpy arguments: float64 arrays of shape (n,) or (n, N), with clear errors.

use std::borrow::Cow;

use numpy::{
    IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray2, PyReadonlyArrayDyn,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::errors::{array_error, raise};

/// Largest number of degrees of freedom the whole-array functions (`reflect_array`,
/// `filter_hs`, `eop`, `sop`) accept.
pub const MAX_DOF: usize = 6;

/// Samples of a float64 numpy argument: the array's own memory when it is C-contiguous,
/// else (Fortran order, strided views) one row-major copy (never a Python object per sample).
pub struct Samples<'py> {
    array: PyReadonlyArrayDyn<'py, f64>,
    copy: Option<Vec<f64>>,
    /// Number of samples.
    pub rows: usize,
    /// Whether the input was one-dimensional (then results are too).
    pub flat: bool,
}

impl Samples<'_> {
    /// Row-major data, `rows * dof` values.
    pub fn data(&self) -> &[f64] {
        match &self.copy {
            Some(c) => c,
            None => self.array.as_slice().unwrap_or(&[]),
        }
    }
}

fn float64_array<'py>(
    py: Python<'py>,
    arg: &str,
    obj: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    obj.extract().map_err(|_| {
        let got = obj
            .getattr("dtype")
            .map(|d| d.to_string())
            .unwrap_or_else(|_| obj.get_type().to_string());
        array_error(
            py,
            arg,
            format!("`{arg}` must be a numpy float64 array, got {got}; use np.asarray({arg}, dtype=float)"),
        )
    })
}

fn borrowed(array: PyReadonlyArrayDyn<'_, f64>, rows: usize, flat: bool) -> Samples<'_> {
    // `as_slice` also accepts Fortran order, whose memory is not row-major.
    let copy = if array.is_c_contiguous() {
        None
    } else {
        Some(array.as_array().iter().copied().collect())
    };
    Samples {
        array,
        copy,
        rows,
        flat,
    }
}

/// Reads `obj` as float64 samples of `dof` components: shape `(n,)` when `dof == 1`, or
/// `(n, dof)`.
pub fn samples<'py>(
    py: Python<'py>,
    arg: &str,
    obj: &Bound<'py, PyAny>,
    dof: usize,
) -> PyResult<Samples<'py>> {
    let array = float64_array(py, arg, obj)?;
    let shape = array.shape().to_vec();
    let (rows, flat) = match shape.as_slice() {
        [n] if dof == 1 => (*n, true),
        [n, d] if *d == dof => (*n, false),
        _ => {
            return Err(array_error(
                py,
                arg,
                format!(
                    "`{arg}` has shape {shape:?}; expected (n,){} or (n, {dof}) for {dof} DOF",
                    if dof == 1 { "" } else { " only for 1 DOF," }
                ),
            ));
        }
    };
    Ok(borrowed(array, rows, flat))
}

/// Reads `obj` as float64 samples of any width from 1 to `max_dof`: shape `(n,)` (1
/// component) or `(n, N)`; returns the samples and N.
pub fn samples_up_to<'py>(
    py: Python<'py>,
    arg: &str,
    obj: &Bound<'py, PyAny>,
    max_dof: usize,
) -> PyResult<(Samples<'py>, usize)> {
    let array = float64_array(py, arg, obj)?;
    let (rows, flat, dof) = match *array.shape() {
        [n] => (n, true, 1),
        [n, d] if (1..=max_dof).contains(&d) => (n, false, d),
        ref s => {
            return Err(array_error(
                py,
                arg,
                format!(
                    "`{arg}` has shape {s:?}; expected (n,) or (n, N) with 1 <= N <= {max_dof}"
                ),
            ));
        }
    };
    Ok((borrowed(array, rows, flat), dof))
}

/// Row-major data of a 2-D float64 array: its own memory when it is C-contiguous, else one
/// copy.
pub fn rows_of<'a>(array: &'a PyReadonlyArray2<'_, f64>) -> Cow<'a, [f64]> {
    match array.as_slice() {
        Ok(s) if array.is_c_contiguous() => Cow::Borrowed(s),
        _ => Cow::Owned(array.as_array().iter().copied().collect()),
    }
}

/// Reads one sample of `dof` components from a float or a sequence of floats.
pub fn sample(py: Python<'_>, arg: &str, obj: &Bound<'_, PyAny>, dof: usize) -> PyResult<Vec<f64>> {
    if let (true, Ok(x)) = (dof == 1, obj.extract::<f64>()) {
        return Ok(vec![x]);
    }
    match obj.extract::<Vec<f64>>() {
        Ok(v) if v.len() == dof => Ok(v),
        _ => Err(array_error(
            py,
            arg,
            format!(
                "`{arg}` must be {} for {dof} DOF",
                if dof == 1 {
                    "a float"
                } else {
                    "a sequence of floats"
                }
            ),
        )),
    }
}

/// Largest number of degrees of freedom of the stateful classes (stabilisers, virtual
/// therapist).
pub const MAX_CLASS_DOF: usize = 3;

/// Refuses a class's `dof` outside `1..=MAX_CLASS_DOF` with `ConfigError` keyed `dof`.
pub fn check_dof(py: Python<'_>, dof: usize) -> PyResult<()> {
    if (1..=MAX_CLASS_DOF).contains(&dof) {
        Ok(())
    } else {
        Err(raise(
            py,
            "ConfigError",
            format!("parameter `dof` = {dof} is outside its allowed range [1, {MAX_CLASS_DOF}]"),
            Some("dof".into()),
        ))
    }
}

/// Refuses two sample arguments of different lengths with `ArrayError` keyed `second`.
pub fn same_rows(
    py: Python<'_>,
    (first, a): (&str, &Samples<'_>),
    (second, b): (&str, &Samples<'_>),
) -> PyResult<()> {
    if a.rows == b.rows {
        Ok(())
    } else {
        Err(array_error(
            py,
            second,
            format!(
                "`{first}` has {} samples but `{second}` has {}",
                a.rows, b.rows
            ),
        ))
    }
}

/// The result of one step: a float for 1 DOF, else a float64 array of the components.
pub fn sample_out(py: Python<'_>, out: &[f64]) -> PyResult<Py<PyAny>> {
    Ok(match out {
        [x] => x.into_pyobject(py)?.into_any().unbind(),
        _ => PyArray1::from_slice(py, out).into_any().unbind(),
    })
}

/// The result of a run over `rows * dof` values: shape `(rows,)` when the input was
/// one-dimensional (`flat`), else `(rows, dof)`.
pub fn run_out(py: Python<'_>, out: Vec<f64>, flat: bool, dof: usize) -> PyResult<Py<PyAny>> {
    let rows = out.len() / dof.max(1);
    let arr = out.into_pyarray(py);
    Ok(if flat {
        arr.into_any().unbind()
    } else {
        arr.reshape([rows, dof])?.into_any().unbind()
    })
}

/// Output columns of the large runs (`MTDPC.run`, `TDPC.run`), recycled (issue 17).
///
/// A fresh column of 10^6 samples is 8 MB of new pages, which the kernel zeroes when they
/// are first touched: for a run's six columns that zeroing cost about as much as the law
/// itself. A column is a numpy array viewing a [`Column`]'s buffer; when numpy frees the
/// array, the buffer goes back to a small process-wide cache (at most [`POOL_MAX_BYTES`] in
/// at most [`POOL_MAX_BUFFERS`] buffers) and the next run of a similar size writes into those
/// pages, already mapped, instead of new ones. Columns below [`POOL_MIN_BYTES`] are left to
/// the allocator. The values written are the same either way: every element of a column is
/// written by the run before numpy sees it.
pub mod columns {
    use std::sync::Mutex;

    use numpy::ndarray::{ArrayView1, ArrayView2};
    use numpy::{Element, PyArray1, PyArray2};
    use pyo3::prelude::*;

    /// Largest total size of the cached buffers (bytes).
    pub const POOL_MAX_BYTES: usize = 64 << 20;
    /// Largest number of cached buffers.
    pub const POOL_MAX_BUFFERS: usize = 12;
    /// Columns smaller than this (bytes) are allocated and freed as usual.
    pub const POOL_MIN_BYTES: usize = 256 << 10;

    struct Pool {
        buffers: Vec<Vec<f64>>,
        bytes: usize,
    }

    static POOL: Mutex<Pool> = Mutex::new(Pool {
        buffers: Vec::new(),
        bytes: 0,
    });

    fn bytes_of(buf: &[f64]) -> usize {
        size_of_val(buf)
    }

    /// A buffer of at least `words` f64 values (its contents are unspecified, the caller
    /// overwrites what it uses): a cached one of between `words` and twice that, else a
    /// fresh zeroed one, faulted in with [`prefault`].
    pub fn buffer(words: usize) -> Vec<f64> {
        if words * size_of::<f64>() >= POOL_MIN_BYTES
            && let Ok(mut pool) = POOL.lock()
        {
            let best = pool
                .buffers
                .iter()
                .enumerate()
                .filter(|(_, b)| b.len() >= words && b.len() / 2 <= words)
                .min_by_key(|(_, b)| b.len())
                .map(|(i, _)| i);
            if let Some(i) = best {
                let buf = pool.buffers.swap_remove(i);
                pool.bytes -= bytes_of(&buf);
                return buf;
            }
        }
        let mut buf = vec![0.0; words];
        prefault(&mut buf);
        buf
    }

    /// Returns a buffer to the cache, or frees it when it is small or the cache is full.
    fn give_back(buf: Vec<f64>) {
        let bytes = bytes_of(&buf);
        if bytes < POOL_MIN_BYTES {
            return;
        }
        if let Ok(mut pool) = POOL.lock()
            && pool.buffers.len() < POOL_MAX_BUFFERS
            && pool.bytes + bytes <= POOL_MAX_BYTES
        {
            pool.bytes += bytes;
            pool.buffers.push(buf);
        }
    }

    /// The owner of a run column's memory: the base object of the numpy array that views
    /// it; its buffer goes back to the cache when the array is freed.
    #[pyclass(name = "_RunColumn", module = "telerehab._telerehab", frozen)]
    pub struct Column {
        buf: Vec<f64>,
    }

    impl Drop for Column {
        fn drop(&mut self) {
            give_back(std::mem::take(&mut self.buf));
        }
    }

    /// The first `len` values of `buf` as a float64 array of shape `(len,)` when `width` is
    /// `None`, else `(len / width, width)`.
    pub fn f64_array(
        py: Python<'_>,
        buf: Vec<f64>,
        len: usize,
        width: Option<usize>,
    ) -> PyResult<Py<PyAny>> {
        assert!(len <= buf.len());
        let ptr = buf.as_ptr();
        array(py, buf, ptr, len, width)
    }

    /// The first `len` bytes of `buf` as a uint8 array of shape `(len,)`.
    pub fn u8_array(py: Python<'_>, buf: Vec<f64>, len: usize) -> PyResult<Py<PyAny>> {
        assert!(len <= buf.len() * size_of::<f64>());
        let ptr = buf.as_ptr().cast::<u8>();
        array(py, buf, ptr, len, None)
    }

    /// The first `len` bytes of `buf` as a mutable byte slice (the fault column).
    pub fn bytes_mut(buf: &mut [f64], len: usize) -> &mut [u8] {
        assert!(len <= size_of_val(buf));
        // SAFETY: `len` bytes lie inside `buf`'s initialised f64 values; u8 has alignment 1
        // and every bit pattern is a valid u8; the slice borrows `buf` mutably.
        unsafe { std::slice::from_raw_parts_mut(buf.as_mut_ptr().cast::<u8>(), len) }
    }

    fn array<T: Element>(
        py: Python<'_>,
        buf: Vec<f64>,
        ptr: *const T,
        len: usize,
        width: Option<usize>,
    ) -> PyResult<Py<PyAny>> {
        // Moving the Vec into the owner does not move its heap buffer, which `ptr` points
        // into; the owner never touches the buffer until it is dropped.
        let owner = Bound::new(py, Column { buf })?.into_any();
        Ok(match width {
            None => {
                // SAFETY: `ptr` points at `len` initialised values of T inside the owner's
                // buffer (checked by the callers), which stays allocated and in place until
                // the owner, the array's base object, is dropped.
                let view = unsafe { ArrayView1::from_shape_ptr(len, ptr) };
                unsafe { PyArray1::borrow_from_array(&view, owner) }
                    .into_any()
                    .unbind()
            }
            Some(w) => {
                let w = w.max(1);
                // SAFETY: as above, `len / w * w <= len` values in row-major order.
                let view = unsafe { ArrayView2::from_shape_ptr((len / w, w), ptr) };
                unsafe { PyArray2::borrow_from_array(&view, owner) }
                    .into_any()
                    .unbind()
            }
        })
    }

    /// Faults in the pages of a freshly allocated (zeroed) column with `madvise` instead of
    /// one page fault per 4 KiB at the first write of the sample loop: `MADV_HUGEPAGE` on
    /// the column's 2 MiB-aligned part (transparent huge pages, where the kernel allows
    /// them), then `MADV_POPULATE_WRITE` (Linux >= 5.14) on all of it. Hints only: on an
    /// older kernel, another system or a small column nothing happens; the values are the
    /// same either way.
    fn prefault<T>(column: &mut [T]) {
        #[cfg(target_os = "linux")]
        {
            const PAGE: usize = 4096;
            const HUGE_PAGE: usize = 2 << 20;
            let bytes = core::mem::size_of_val(column);
            if bytes < 64 * PAGE {
                return;
            }
            let start = column.as_mut_ptr() as usize;
            let end = start + bytes;
            let huge = start.next_multiple_of(HUGE_PAGE);
            let first = start.next_multiple_of(PAGE);
            // SAFETY: both ranges lie inside `column`'s allocation, which is writable and
            // zero-initialised; MADV_HUGEPAGE and MADV_POPULATE_WRITE only change how its
            // pages are backed and faulted in (no content change), and their failures are
            // ignored.
            unsafe {
                if end >= huge + HUGE_PAGE {
                    let len = (end - huge) / HUGE_PAGE * HUGE_PAGE;
                    libc::madvise(huge as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
                }
                let len = (end - first) / PAGE * PAGE;
                libc::madvise(first as *mut libc::c_void, len, libc::MADV_POPULATE_WRITE);
            }
        }
        #[cfg(not(target_os = "linux"))]
        let _ = column;
    }
}
