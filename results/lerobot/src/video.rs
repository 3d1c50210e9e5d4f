//! AV1 video in MP4, pure Rust: rav1e encodes, muxide muxes.
//!
//! Frames are converted to 8-bit yuv420p with BT.601's limited-range matrix (what decoders assume
//! for standard-definition video and what the stream signals), so a decoder's RGB comes back
//! within the codec's tolerance. Every episode is encoded on its own (its first frame a keyframe)
//! and appended to the file at `from_timestamp`, so that episodes decode independently; within
//! an episode a keyframe comes every `gop` frames (LeRobot uses 2, for random access in training).

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use muxide::api::{Muxer, MuxerBuilder, VideoCodec};
use rav1e::prelude::*;

use crate::episode::Image;
use crate::{io_error, Error};

pub struct Av1File {
    pub path: PathBuf,
    muxer: Muxer<BufWriter<File>>,
    side: usize,
    fps: u32,
    quantizer: u8,
    speed: u8,
    gop: u64,
    /// Frames written so far: the next episode's first frame number.
    pub frames: u64,
    pub bytes: u64,
}

impl Av1File {
    pub fn create(
        path: &Path,
        side: u32,
        fps: u32,
        (quantizer, speed, gop): (u8, u8, u64),
    ) -> Result<Av1File, Error> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| io_error(dir, e))?;
        }
        let file = File::create(path).map_err(|e| io_error(path, e))?;
        let muxer = MuxerBuilder::new(BufWriter::new(file))
            .video(VideoCodec::Av1, side, side, fps as f64)
            .build()
            .map_err(|e| io_error(path, e))?;
        Ok(Av1File {
            path: path.to_path_buf(),
            muxer,
            side: side as usize,
            fps,
            quantizer,
            speed,
            gop,
            frames: 0,
            bytes: 0,
        })
    }

    fn config(&self) -> Config {
        let mut encoder = EncoderConfig::with_speed_preset(self.speed);
        encoder.width = self.side;
        encoder.height = self.side;
        encoder.time_base = Rational::new(1, self.fps as u64);
        encoder.bit_depth = 8;
        encoder.chroma_sampling = ChromaSampling::Cs420;
        encoder.pixel_range = PixelRange::Limited;
        encoder.color_description = Some(ColorDescription {
            color_primaries: ColorPrimaries::BT601,
            transfer_characteristics: TransferCharacteristics::BT601,
            matrix_coefficients: MatrixCoefficients::BT601,
        });
        encoder.quantizer = self.quantizer as usize;
        encoder.low_latency = true;
        encoder.set_key_frame_interval(1, self.gop);
        // One thread per encoder: the exporter runs cameras side by side, and the output must not
        // depend on the machine.
        Config::new().with_encoder_config(encoder).with_threads(1)
    }

    /// Encodes one episode's frames and appends them; returns its (from, to) timestamps.
    pub fn append(&mut self, images: &[Image]) -> Result<(f64, f64), Error> {
        let packets = encode(&self.config(), self.side, images)
            .map_err(|e| Error::Io(format!("{}: AV1 encoder: {e}", self.path.display())))?;
        let first = self.frames;
        for (frame, data, key) in packets {
            let pts = (first + frame) as f64 / self.fps as f64;
            self.bytes += data.len() as u64;
            self.muxer
                .write_video(pts, &data, key)
                .map_err(|e| io_error(&self.path, e))?;
        }
        self.frames += images.len() as u64;
        let fps = self.fps as f64;
        Ok((first as f64 / fps, self.frames as f64 / fps))
    }

    pub fn finish(self) -> Result<(), Error> {
        let path = self.path;
        self.muxer.finish().map_err(|e| io_error(&path, e))
    }
}

/// The packets of `images` in order: (frame number, OBUs, keyframe).
fn encode(
    config: &Config,
    side: usize,
    images: &[Image],
) -> Result<Vec<(u64, Vec<u8>, bool)>, String> {
    let mut context: Context<u8> = config.new_context().map_err(|e| e.to_string())?;
    let mut packets = Vec::with_capacity(images.len());
    let mut drain = |context: &mut Context<u8>| -> Result<bool, String> {
        loop {
            match context.receive_packet() {
                Ok(packet) => packets.push((
                    packet.input_frameno,
                    packet.data,
                    packet.frame_type == FrameType::KEY,
                )),
                Err(EncoderStatus::Encoded) => {}
                Err(EncoderStatus::NeedMoreData) => return Ok(false),
                Err(EncoderStatus::LimitReached) => return Ok(true),
                Err(e) => return Err(e.to_string()),
            }
        }
    };
    let (mut y, mut u, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for image in images {
        rgb_to_yuv420(&image.rgb, side, &mut y, &mut u, &mut v);
        let mut frame = context.new_frame();
        frame.planes[0].copy_from_raw_u8(&y, side, 1);
        frame.planes[1].copy_from_raw_u8(&u, side.div_ceil(2), 1);
        frame.planes[2].copy_from_raw_u8(&v, side.div_ceil(2), 1);
        context.send_frame(frame).map_err(|e| e.to_string())?;
        drain(&mut context)?;
    }
    context.flush();
    while !drain(&mut context)? {}
    Ok(packets)
}

/// BT.601 limited range; chroma averaged over each 2x2 block (an odd last row or column repeats
/// its edge).
pub fn rgb_to_yuv420(rgb: &[u8], side: usize, y: &mut Vec<u8>, u: &mut Vec<u8>, v: &mut Vec<u8>) {
    let half = side.div_ceil(2);
    y.clear();
    u.clear();
    v.clear();
    let pixel = |x: usize, row: usize| {
        let i = (row * side + x) * 3;
        (rgb[i] as f32, rgb[i + 1] as f32, rgb[i + 2] as f32)
    };
    for row in 0..side {
        for x in 0..side {
            let (r, g, b) = pixel(x, row);
            y.push((16.0 + 0.256_788 * r + 0.504_129 * g + 0.097_906 * b).round() as u8);
        }
    }
    for row in 0..half {
        for x in 0..half {
            let (mut r, mut g, mut b) = (0.0, 0.0, 0.0);
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let p = pixel((2 * x + dx).min(side - 1), (2 * row + dy).min(side - 1));
                (r, g, b) = (r + p.0 / 4.0, g + p.1 / 4.0, b + p.2 / 4.0);
            }
            u.push((128.0 - 0.148_223 * r - 0.290_993 * g + 0.439_216 * b).round() as u8);
            v.push((128.0 + 0.439_216 * r - 0.367_788 * g - 0.071_427 * b).round() as u8);
        }
    }
}
