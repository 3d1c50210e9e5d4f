//! AV1 decoding for imports: rav1d 1.1.0 (the Rust port of dav1d, its assembly off) through its
//! dav1d-compatible interface, which is `unsafe extern "C"`. This module is the crate's only
//! unsafe code; every call follows the contract in rav1d's documentation of that function.

use std::mem::MaybeUninit;
use std::ptr::NonNull;

use rav1d::include::dav1d::data::Dav1dData;
use rav1d::include::dav1d::dav1d::{Dav1dContext, Dav1dSettings};
use rav1d::include::dav1d::headers::{DAV1D_MC_BT709, DAV1D_PIXEL_LAYOUT_I420};
use rav1d::include::dav1d::picture::Dav1dPicture;
use rav1d::src::lib::{
    dav1d_close, dav1d_data_create, dav1d_data_unref, dav1d_default_settings, dav1d_get_picture,
    dav1d_open, dav1d_picture_unref, dav1d_send_data,
};

/// dav1d's "try again" (negated EAGAIN): the decoder wants its pictures taken, or has none.
const AGAIN: i32 = -11;

pub struct Decoder {
    context: Option<Dav1dContext>,
}

/// A decoded frame as packed RGB.
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

impl Decoder {
    pub fn new() -> Result<Decoder, String> {
        let mut settings = MaybeUninit::<Dav1dSettings>::uninit();
        // SAFETY: dav1d_default_settings writes every field of the settings it is given.
        let mut settings = unsafe {
            dav1d_default_settings(NonNull::new(settings.as_mut_ptr()).expect("a stack pointer"));
            settings.assume_init()
        };
        settings.n_threads = 1;
        settings.max_frame_delay = 1;
        let mut context: Option<Dav1dContext> = None;
        // SAFETY: both pointers are valid for the call; dav1d_open writes the context.
        let result = unsafe {
            dav1d_open(
                Some(NonNull::from(&mut context)),
                Some(NonNull::from(&mut settings)),
            )
        };
        match (result.0, context) {
            (0, Some(_)) => Ok(Decoder { context }),
            (code, _) => Err(format!("cannot start the AV1 decoder (error {code})")),
        }
    }

    /// Decodes one sample (a temporal unit) and appends the frames it completes to `out`.
    pub fn decode(&mut self, sample: &[u8], out: &mut Vec<Frame>) -> Result<(), String> {
        let mut data = Dav1dData::default();
        // SAFETY: `data` is valid to write; the returned buffer has `sample.len()` bytes.
        let buffer = unsafe { dav1d_data_create(Some(NonNull::from(&mut data)), sample.len()) };
        if buffer.is_null() {
            return Err("the AV1 decoder could not allocate a sample".into());
        }
        // SAFETY: `buffer` holds `sample.len()` bytes and does not overlap `sample`.
        unsafe { std::ptr::copy_nonoverlapping(sample.as_ptr(), buffer, sample.len()) };
        while data.sz > 0 {
            // SAFETY: the context is open; `data` came from dav1d_data_create.
            let result = unsafe { dav1d_send_data(self.context, Some(NonNull::from(&mut data))) };
            match result.0 {
                0 => {}
                AGAIN => self.drain(out)?,
                code => {
                    // SAFETY: `data` still holds its reference after a refused send.
                    unsafe { dav1d_data_unref(Some(NonNull::from(&mut data))) };
                    return Err(format!("AV1 decoder error {code}"));
                }
            }
        }
        self.drain(out)
    }

    /// Takes every picture the decoder has ready.
    pub fn drain(&mut self, out: &mut Vec<Frame>) -> Result<(), String> {
        loop {
            let mut picture = Dav1dPicture::default();
            // SAFETY: the context is open; `picture` is valid to write.
            let result =
                unsafe { dav1d_get_picture(self.context, Some(NonNull::from(&mut picture))) };
            match result.0 {
                0 => {
                    let frame = to_rgb(&picture);
                    // SAFETY: the picture came from dav1d_get_picture and is released once.
                    unsafe { dav1d_picture_unref(Some(NonNull::from(&mut picture))) };
                    out.push(frame?);
                }
                AGAIN => return Ok(()),
                code => return Err(format!("AV1 decoder error {code}")),
            }
        }
    }
}

impl Drop for Decoder {
    fn drop(&mut self) {
        // SAFETY: the context came from dav1d_open and is closed once (it is set to None).
        unsafe { dav1d_close(Some(NonNull::from(&mut self.context))) };
    }
}

/// 8-bit 4:2:0 to RGB with the matrix and range the stream signals (BT.709 when it says so,
/// BT.601 otherwise, as decoders assume for unlabelled video).
fn to_rgb(picture: &Dav1dPicture) -> Result<Frame, String> {
    let p = &picture.p;
    if p.bpc != 8 || p.layout != DAV1D_PIXEL_LAYOUT_I420 {
        return Err(format!(
            "AV1 frames are {}-bit, layout {}; the harness reads 8-bit 4:2:0 (yuv420p)",
            p.bpc, p.layout
        ));
    }
    let (width, height) = (p.w as usize, p.h as usize);
    // SAFETY: a decoded picture has its sequence header.
    let header = picture.seq_hdr.map(|h| unsafe { h.as_ref() });
    let bt709 = header.is_some_and(|h| h.mtrx == DAV1D_MC_BT709);
    let full_range = header.is_some_and(|h| h.color_range != 0);
    let [y, u, v] = picture.data.map(|d| d.map(|d| d.as_ptr() as *const u8));
    let (Some(y), Some(u), Some(v)) = (y, u, v) else {
        return Err("an AV1 picture without planes".into());
    };
    let (y_stride, uv_stride) = (picture.stride[0], picture.stride[1]);
    let (kr, kb) = if bt709 {
        (0.2126, 0.0722)
    } else {
        (0.299, 0.114)
    };
    let kg = 1.0 - kr - kb;
    let mut rgb = Vec::with_capacity(width * height * 3);
    for row in 0..height {
        for x in 0..width {
            // SAFETY: the planes hold `height` rows of `stride` bytes (chroma half of each).
            let (luma, cb, cr) = unsafe {
                (
                    *y.offset(row as isize * y_stride + x as isize) as f32,
                    *u.offset((row / 2) as isize * uv_stride + (x / 2) as isize) as f32,
                    *v.offset((row / 2) as isize * uv_stride + (x / 2) as isize) as f32,
                )
            };
            let (l, pb, pr) = if full_range {
                (luma / 255.0, (cb - 128.0) / 255.0, (cr - 128.0) / 255.0)
            } else {
                (
                    (luma - 16.0) / 219.0,
                    (cb - 128.0) / 224.0,
                    (cr - 128.0) / 224.0,
                )
            };
            let r = l + 2.0 * (1.0 - kr) * pr;
            let b = l + 2.0 * (1.0 - kb) * pb;
            let g = (l - kr * r - kb * b) / kg;
            for c in [r, g, b] {
                rgb.push((c * 255.0).round().clamp(0.0, 255.0) as u8);
            }
        }
    }
    Ok(Frame { width, height, rgb })
}
