//! Camera frames as pictures on a demo's time axis, for people reviewing it (the studio's
//! Review screen, rerun recordings).

/// A camera frame to show at its time.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    /// The camera's name.
    pub camera: String,
    /// Seconds on the demo's (resampled) time axis.
    pub t: f64,
    /// The pixels.
    pub pixels: Pixels,
}

/// What a [`Picture`] holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Pixels {
    /// 8-bit RGB, row-major.
    Rgb8 {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// `width × height × 3` bytes.
        data: Vec<u8>,
    },
    /// 8-bit grey, row-major.
    Mono8 {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// `width × height` bytes.
        data: Vec<u8>,
    },
    /// A JPEG or PNG file's bytes.
    Encoded(Vec<u8>),
}
