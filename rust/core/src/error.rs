use thiserror::Error;

/// Every failure of the core. The binding crate maps each variant onto one Python exception.
#[derive(Debug, Error)]
pub enum CoreError {
    /// A setting outside its allowed values: `param` names it, `allowed` says what is accepted.
    #[error("invalid {param}: {got}; allowed: {allowed}")]
    InvalidArgument { param: &'static str, got: String, allowed: String },
    /// A buffer whose length does not match the configured frame.
    #[error("{what} has length {got}, expected {expected}")]
    Shape { what: &'static str, got: usize, expected: usize },
    /// The indexed frame holds a colour index whose RGB value has not been learned yet.
    #[error("invalid indices: a colour index the palette has not learned")]
    UnknownColour,
    #[error(transparent)]
    Torch(#[from] tch::TchError),
    /// A failure of the host the core runs in (an [`Emulator`](crate::frameskip::Emulator)
    /// callback, the caller's runtime), carried through unchanged so the host can re-raise it.
    #[error(transparent)]
    Host(Box<dyn std::error::Error + Send + Sync>),
}

impl CoreError {
    pub fn invalid(param: &'static str, got: impl ToString, allowed: impl ToString) -> Self {
        CoreError::InvalidArgument { param, got: got.to_string(), allowed: allowed.to_string() }
    }
}

pub type Result<T> = std::result::Result<T, CoreError>;
