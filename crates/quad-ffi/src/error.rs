//! Return codes, the per-thread last-error message, the panic guard and the pointer
//! helpers every entry point uses.

use core::cell::RefCell;
use core::ffi::{c_char, c_int};
use core::fmt::{self, Write};
use core::panic::AssertUnwindSafe;
use quad_ctrl::CtrlError;
use quad_dyn::DynError;
use std::panic::catch_unwind;

/// Return codes of every `int` function: 0 ok, negative an error (no output written),
/// positive a warning (the output is valid and finite).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QuadrsCode {
    /// Success.
    Ok = 0,
    /// Warning: a documented fallback produced the command (MPC: the QP failed and the
    /// shifted previous plan or the saturated LQR move was applied; NDI: the inversion
    /// was singular and the hover fallback applied; ANDI: the filter skipped or restarted).
    WarnFallback = 1,
    /// Warning: the MPC step's deadline (`QuadrsMpcSettings.deadline`) passed before a plan
    /// was certified; the fallback command was applied.
    WarnDeadline = 2,
    /// A required pointer argument is NULL.
    ErrNull = -1,
    /// A settings struct's `struct_size` is not the size this library knows (set it with
    /// the matching `*_settings_default`).
    ErrStructSize = -2,
    /// A physical parameter (`QuadrsParams`) is invalid; `quadrs_last_error` names it.
    ErrParams = -3,
    /// A setting is invalid; `quadrs_last_error` names it and its valid range.
    ErrSettings = -4,
    /// An input (state, time, measurement, setpoint, wind) holds NaN or infinity.
    ErrNonFinite = -5,
    /// An argument is out of range (a time step <= 0, no setpoint rows or more than the
    /// object holds, a misaligned array).
    ErrArgument = -6,
    /// A numerical failure (a Riccati equation without a stabilizing solution at setup, a
    /// filter update that failed, a model step that left the finite range).
    ErrNumerical = -7,
    /// The QP solver could not be set up.
    ErrSolverSetup = -8,
    /// Internal error: a panic was caught at the boundary (please report). The object
    /// involved is poisoned.
    ErrPanic = -9,
    /// The object was poisoned by an earlier internal error; free it and build a new one.
    ErrPoisoned = -10,
}

impl QuadrsCode {
    /// Every code, for tests and documentation.
    pub fn all() -> [Self; 13] {
        [
            Self::Ok,
            Self::WarnFallback,
            Self::WarnDeadline,
            Self::ErrNull,
            Self::ErrStructSize,
            Self::ErrParams,
            Self::ErrSettings,
            Self::ErrNonFinite,
            Self::ErrArgument,
            Self::ErrNumerical,
            Self::ErrSolverSetup,
            Self::ErrPanic,
            Self::ErrPoisoned,
        ]
    }

    /// The code as returned through the ABI.
    pub fn as_int(self) -> c_int {
        self as c_int
    }

    /// Static description (the text of [`quadrs_strerror`]).
    pub fn describe(self) -> &'static core::ffi::CStr {
        match self {
            Self::Ok => c"ok",
            Self::WarnFallback => c"warning: a fallback produced the command (valid and finite)",
            Self::WarnDeadline => {
                c"warning: the step's deadline (or work budget) ran out before a plan was certified; the fallback command was applied"
            }
            Self::ErrNull => c"error: a required pointer argument is NULL",
            Self::ErrStructSize => {
                c"error: struct_size does not match this library (use the *_settings_default functions)"
            }
            Self::ErrParams => c"error: invalid physical parameter (see quadrs_last_error)",
            Self::ErrSettings => c"error: invalid setting (see quadrs_last_error)",
            Self::ErrNonFinite => c"error: non-finite input (NaN or infinity)",
            Self::ErrArgument => c"error: argument out of range (see quadrs_last_error)",
            Self::ErrNumerical => c"error: numerical failure (see quadrs_last_error)",
            Self::ErrSolverSetup => c"error: the QP solver could not be set up",
            Self::ErrPanic => c"error: internal error caught at the C boundary (please report)",
            Self::ErrPoisoned => {
                c"error: object unusable after an earlier internal error; free it and build a new one"
            }
        }
    }
}

/// Static, NUL-terminated description of a return code; never NULL (an unknown code
/// gives "unknown quadrs return code").
#[no_mangle]
pub extern "C" fn quadrs_strerror(code: c_int) -> *const c_char {
    QuadrsCode::all()
        .iter()
        .find(|c| c.as_int() == code)
        .map_or(c"unknown quadrs return code", |c| c.describe())
        .as_ptr()
}

/// Capacity of the last-error message (bytes, with the terminating NUL).
const MSG_CAP: usize = 256;

/// A fixed buffer for the last-error message: written without allocating.
struct Msg {
    bytes: [u8; MSG_CAP],
    len: usize,
}

impl Write for Msg {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for ch in s.chars() {
            let mut b = [0u8; 4];
            let e = ch.encode_utf8(&mut b).as_bytes();
            // keep room for the NUL; drop what does not fit (whole characters only)
            if self.len + e.len() >= MSG_CAP {
                return Ok(());
            }
            self.bytes[self.len..self.len + e.len()].copy_from_slice(e);
            self.len += e.len();
        }
        Ok(())
    }
}

thread_local! {
    // const-initialized and without a destructor: first use on a thread does not allocate
    static LAST: RefCell<Msg> = const { RefCell::new(Msg { bytes: [0; MSG_CAP], len: 0 }) };
}

/// Message of the last call on this thread that returned a non-zero code (naming the
/// setting or argument and its valid range), "" before any. NUL-terminated, owned by the
/// library, valid until the next quadrs call on this thread; never NULL.
#[no_mangle]
pub extern "C" fn quadrs_last_error() -> *const c_char {
    LAST.try_with(|m| m.borrow().bytes.as_ptr().cast::<c_char>())
        .unwrap_or(c"".as_ptr())
}

fn set_last(args: fmt::Arguments<'_>) {
    let _ = LAST.try_with(|m| {
        if let Ok(mut m) = m.try_borrow_mut() {
            m.len = 0;
            let _ = m.write_fmt(args);
            let n = m.len;
            m.bytes[n] = 0;
        }
    });
}

/// What went wrong, for the message.
#[derive(Debug, Clone)]
pub(crate) enum Detail {
    Str(&'static str),
    Null(&'static str),
    Ctrl(CtrlError),
    Dyn(DynError),
    Size {
        what: &'static str,
        given: usize,
        expected: usize,
    },
}

impl fmt::Display for Detail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Str(s) => f.write_str(s),
            Self::Null(what) => write!(f, "`{what}` is NULL"),
            Self::Ctrl(e) => write!(f, "{e}"),
            Self::Dyn(e) => write!(f, "{e}"),
            Self::Size {
                what,
                given,
                expected,
            } => {
                let why = if given < expected {
                    "too small (an uninitialized struct, or a header older than the library's oldest supported)"
                } else {
                    "larger than this library knows (a header newer than the library: link the matching libquadrs)"
                };
                write!(
                    f,
                    "`{what}.struct_size` = {given}, this library expects {expected}: {why}"
                )
            }
        }
    }
}

/// An error or warning on its way to the caller.
#[derive(Debug, Clone)]
pub(crate) struct Fail {
    pub code: QuadrsCode,
    pub detail: Detail,
}

impl Fail {
    pub fn new(code: QuadrsCode, detail: &'static str) -> Self {
        Self {
            code,
            detail: Detail::Str(detail),
        }
    }

    pub fn null(what: &'static str) -> Self {
        Self {
            code: QuadrsCode::ErrNull,
            detail: Detail::Null(what),
        }
    }

    /// A construction error: bad settings or parameters, a numerical or solver failure.
    pub fn setup(e: CtrlError) -> Self {
        let code = match &e {
            CtrlError::Dyn(DynError::InvalidParam { .. }) => QuadrsCode::ErrParams,
            CtrlError::Dyn(_)
            | CtrlError::InvalidSetting { .. }
            | CtrlError::NonFiniteObservation { .. }
            | CtrlError::TooLarge { .. } => QuadrsCode::ErrSettings,
            CtrlError::Numerical { .. } => QuadrsCode::ErrNumerical,
            CtrlError::SolverSetup(_) => QuadrsCode::ErrSolverSetup,
            CtrlError::Interrupted => QuadrsCode::ErrPanic,
        };
        Self {
            code,
            detail: Detail::Ctrl(e),
        }
    }

    /// A run-time error (step, update, set_reference).
    pub fn run(e: CtrlError) -> Self {
        let code = match &e {
            CtrlError::NonFiniteObservation { .. } | CtrlError::Dyn(DynError::NonFinite { .. }) => {
                QuadrsCode::ErrNonFinite
            }
            CtrlError::InvalidSetting { .. } | CtrlError::Dyn(_) | CtrlError::TooLarge { .. } => {
                QuadrsCode::ErrArgument
            }
            _ => QuadrsCode::ErrNumerical,
        };
        Self {
            code,
            detail: Detail::Ctrl(e),
        }
    }

    pub fn params(e: DynError) -> Self {
        Self {
            code: QuadrsCode::ErrParams,
            detail: Detail::Dyn(e),
        }
    }
}

/// Run an entry point under the panic guard; record the message of a non-zero code.
pub(crate) fn guard(f: impl FnOnce() -> Result<QuadrsCode, Fail>) -> c_int {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(QuadrsCode::Ok)) => 0,
        Ok(Ok(code)) => code.as_int(),
        Ok(Err(fail)) => {
            set_last(format_args!("{}", fail.detail));
            fail.code.as_int()
        }
        Err(_) => {
            set_last(format_args!(
                "internal error: a panic was caught at the C boundary (please report)"
            ));
            QuadrsCode::ErrPanic.as_int()
        }
    }
}

/// Record the message of a warning (the call then returns `code`).
pub(crate) fn warn(code: QuadrsCode, msg: &'static str) -> QuadrsCode {
    set_last(format_args!("{msg}"));
    code
}

/// The value behind an opaque C handle and its poison flag.
pub(crate) struct Handle<T> {
    pub inner: T,
    /// Set while a call runs; left set when that call panicked.
    poisoned: bool,
}

/// An opaque C type (`QuadrsMpc`, ...): a [`Handle`] in a struct cbindgen declares opaque.
pub(crate) trait Opaque: Sized {
    type Inner;
    fn wrap(h: Handle<Self::Inner>) -> Self;
    fn handle(&mut self) -> &mut Handle<Self::Inner>;
    fn handle_ref(&self) -> &Handle<Self::Inner>;
}

/// Implement [`Opaque`] for the C type `$name`, declared beside as
/// `pub struct $name(Handle<$inner>);` (written out, so that cbindgen sees it and
/// declares it opaque in the header).
macro_rules! opaque {
    ($name:ident, $inner:ty) => {
        impl crate::error::Opaque for $name {
            type Inner = $inner;
            fn wrap(h: crate::error::Handle<$inner>) -> Self {
                Self(h)
            }
            fn handle(&mut self) -> &mut crate::error::Handle<$inner> {
                &mut self.0
            }
            fn handle_ref(&self) -> &crate::error::Handle<$inner> {
                &self.0
            }
        }
    };
}
pub(crate) use opaque;

fn poisoned() -> Fail {
    Fail::new(
        QuadrsCode::ErrPoisoned,
        "this object was poisoned by an earlier internal error; free it and build a new one",
    )
}

/// Run `f` on the object behind `h` under the guard, poisoning it if `f` panics.
///
/// # Safety
/// `h` is NULL or a pointer returned by the matching `*_new` and not yet freed, not used
/// by another thread during the call.
pub(crate) unsafe fn with_handle<O: Opaque>(
    h: *mut O,
    what: &'static str,
    f: impl FnOnce(&mut O::Inner) -> Result<QuadrsCode, Fail>,
) -> c_int {
    guard(|| {
        // SAFETY: by the caller's contract `h` is NULL or a live, exclusively used
        // object from `Box::into_raw` in `*_new`.
        let h = unsafe { h.as_mut() }.ok_or(Fail::null(what))?.handle();
        if h.poisoned {
            return Err(poisoned());
        }
        h.poisoned = true;
        let r = f(&mut h.inner);
        h.poisoned = false;
        r
    })
}

/// Read-only variant of [`with_handle`] (nothing is modified, so nothing is poisoned).
///
/// # Safety
/// As [`with_handle`].
pub(crate) unsafe fn with_handle_ref<O: Opaque>(
    h: *const O,
    what: &'static str,
    f: impl FnOnce(&O::Inner) -> Result<QuadrsCode, Fail>,
) -> c_int {
    guard(|| {
        // SAFETY: by the caller's contract `h` is NULL or a live object from `*_new`.
        let h = unsafe { h.as_ref() }.ok_or(Fail::null(what))?.handle_ref();
        if h.poisoned {
            return Err(poisoned());
        }
        f(&h.inner)
    })
}

/// Box `value` and write its handle to `*out`.
///
/// # Safety
/// `out` is non-NULL and valid for one pointer write.
pub(crate) unsafe fn publish<O: Opaque>(out: *mut *mut O, value: O::Inner) {
    let p = Box::into_raw(Box::new(O::wrap(Handle {
        inner: value,
        poisoned: false,
    })));
    // SAFETY: `out` is valid for a pointer write (caller's contract).
    unsafe { out.write_unaligned(p) };
}

/// Free an object from `*_new` (NULL is a no-op).
///
/// # Safety
/// `h` is NULL or a pointer from the matching `*_new`, not freed before, not in use.
pub(crate) unsafe fn free_handle<O: Opaque>(h: *mut O) {
    if h.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `h` came from `Box::into_raw` in `*_new` and is freed once (caller).
        drop(unsafe { Box::from_raw(h) });
    }));
}

/// Write NULL to `*out` first, so that every error leaves it NULL.
///
/// # Safety
/// `out` is NULL or valid for one pointer write.
pub(crate) unsafe fn clear_out<T>(out: *mut *mut T, what: &'static str) -> Result<(), Fail> {
    if out.is_null() {
        return Err(Fail::null(what));
    }
    // SAFETY: non-NULL and valid for a pointer write (caller's contract).
    unsafe { out.write_unaligned(core::ptr::null_mut()) };
    Ok(())
}

/// Read `N` doubles from `p`.
///
/// # Safety
/// `p` is NULL or points to `N` readable doubles (any alignment).
pub(crate) unsafe fn read_array<const N: usize>(
    p: *const f64,
    what: &'static str,
) -> Result<[f64; N], Fail> {
    if p.is_null() {
        return Err(Fail::null(what));
    }
    // SAFETY: `p` points to N readable doubles (caller's contract); read unaligned
    // by value, so the memory may also be an output of the same call.
    Ok(unsafe { p.cast::<[f64; N]>().read_unaligned() })
}

/// Like [`read_array`], and every entry finite.
///
/// # Safety
/// As [`read_array`].
pub(crate) unsafe fn read_finite<const N: usize>(
    p: *const f64,
    what: &'static str,
) -> Result<[f64; N], Fail> {
    // SAFETY: forwarded contract.
    let v = unsafe { read_array::<N>(p, what) }?;
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(Fail {
            code: QuadrsCode::ErrNonFinite,
            detail: Detail::Str(non_finite_msg(what)),
        })
    }
}

fn non_finite_msg(what: &'static str) -> &'static str {
    match what {
        "x" => "`x` (state) holds NaN or infinity",
        "u" => "`u` (rotor thrusts) holds NaN or infinity",
        "wind" => "`wind` (force) holds NaN or infinity",
        "position" => "`position` holds NaN or infinity",
        "rows" => "`rows` holds NaN or infinity",
        "x0" => "`x0` holds NaN or infinity",
        _ => "an input holds NaN or infinity",
    }
}

/// Check that `p` is non-NULL (an output array).
pub(crate) fn out_ptr(p: *mut f64, what: &'static str) -> Result<*mut f64, Fail> {
    if p.is_null() {
        Err(Fail::null(what))
    } else {
        Ok(p)
    }
}

/// Write `N` doubles to `p` (checked non-NULL).
///
/// # Safety
/// `p` points to `N` writable doubles (any alignment).
pub(crate) unsafe fn write_array<const N: usize>(p: *mut f64, v: &[f64; N]) {
    // SAFETY: `p` points to N writable doubles (caller's contract).
    unsafe { p.cast::<[f64; N]>().write_unaligned(*v) };
}

/// A finite time (s).
pub(crate) fn finite_time(t: f64) -> Result<f64, Fail> {
    if t.is_finite() {
        Ok(t)
    } else {
        Err(Fail::new(
            QuadrsCode::ErrNonFinite,
            "`t` (time, s) is NaN or infinity",
        ))
    }
}

/// Read a versioned settings struct: check NULL and `struct_size` before reading it all.
///
/// # Safety
/// `p` is NULL or points to a readable `T` whose first field is a `size_t struct_size`
/// giving how many bytes are readable.
pub(crate) unsafe fn read_settings<T: Copy>(p: *const T, what: &'static str) -> Result<T, Fail> {
    if p.is_null() {
        return Err(Fail::null(what));
    }
    // SAFETY: every settings struct starts with `size_t struct_size` (repr(C)), so the
    // first word is readable whatever the caller's struct version.
    let given = unsafe { p.cast::<usize>().read_unaligned() };
    let expected = core::mem::size_of::<T>();
    if given != expected {
        return Err(Fail {
            code: QuadrsCode::ErrStructSize,
            detail: Detail::Size {
                what,
                given,
                expected,
            },
        });
    }
    // SAFETY: struct_size says the caller's struct is this library's `T`.
    Ok(unsafe { p.read_unaligned() })
}

/// A C boolean setting: 0 or 1, anything else an error naming it.
pub(crate) fn flag(v: c_int, name: &'static str) -> Result<bool, Fail> {
    match v {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(Fail::setup(CtrlError::InvalidSetting {
            name,
            reason: "must be 0 or 1",
        })),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stand-in object for the guard test.
    struct Probe(Handle<u32>);
    opaque!(Probe, u32);

    /// The last-line guard: a panic inside a call returns `ErrPanic` instead of
    /// unwinding into C, and the object answers `ErrPoisoned` from then on.
    #[test]
    fn a_panic_is_caught_at_the_boundary_and_poisons_the_object() {
        let mut h: *mut Probe = core::ptr::null_mut();
        // SAFETY: `h` is a valid out pointer; the object is used by this thread only
        // and freed once.
        unsafe {
            publish(&mut h, 7);
            let ok = with_handle(h, "h", |v| {
                *v += 1;
                Ok(QuadrsCode::Ok)
            });
            assert_eq!(ok, 0);
            let rc = with_handle(h, "h", |_| -> Result<QuadrsCode, Fail> {
                panic!("probe: a deliberate panic")
            });
            assert_eq!(rc, QuadrsCode::ErrPanic.as_int());
            let again = with_handle(h, "h", |_| Ok(QuadrsCode::Ok));
            assert_eq!(again, QuadrsCode::ErrPoisoned.as_int());
            let read = with_handle_ref(h, "h", |_| Ok(QuadrsCode::Ok));
            assert_eq!(read, QuadrsCode::ErrPoisoned.as_int());
            free_handle(h);
        }
        assert_eq!(
            guard(|| -> Result<QuadrsCode, Fail> { panic!("probe") }),
            QuadrsCode::ErrPanic.as_int()
        );
    }

    #[test]
    fn long_messages_are_cut_at_a_character_boundary() {
        set_last(format_args!("{}", "é".repeat(400)));
        // SAFETY: NUL-terminated buffer of this thread.
        let s = unsafe { core::ffi::CStr::from_ptr(quadrs_last_error()) };
        let s = s.to_str().expect("valid UTF-8");
        assert!(s.len() < MSG_CAP && s.len() >= MSG_CAP - 4);
    }
}
