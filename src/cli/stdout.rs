//! What the commands print on stdout, written so that a reader that goes away
//! (`isocast info FILE | head`) ends the command quietly instead of in a panic:
//! `say!`/`sayln!` return the write's error, and [`is_broken_pipe`] lets `main` tell it
//! apart from a real failure.

/// `print!` that returns the write's `io::Error` instead of panicking.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// `println!` that returns the write's `io::Error` instead of panicking.
macro_rules! sayln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

pub(crate) use {say, sayln};

/// Whether `e` is stdout's reader having gone away (EPIPE): the command stops quietly.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
