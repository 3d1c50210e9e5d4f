//! PNG files a person can open: RGB, depth as 16-bit millimetres, segmentation as 16-bit ids.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

fn write(
    path: &Path,
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> std::io::Result<()> {
    let file = File::create(path)?;
    encode(BufWriter::new(file), width, height, color, depth, data)
}

fn encode<W: std::io::Write>(
    out: W,
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> std::io::Result<()> {
    let mut encoder = png::Encoder::new(out, width, height);
    encoder.set_color(color);
    encoder.set_depth(depth);
    let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
    writer
        .write_image_data(data)
        .map_err(std::io::Error::other)?;
    writer.finish().map_err(std::io::Error::other)
}

/// An RGB image as PNG bytes (for recordings).
pub fn rgb_png(width: u32, height: u32, rgb: &[u8]) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    encode(
        &mut bytes,
        width,
        height,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        rgb,
    )?;
    Ok(bytes)
}

pub fn write_rgb(path: &Path, width: u32, height: u32, rgb: &[u8]) -> std::io::Result<()> {
    write(
        path,
        width,
        height,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        rgb,
    )
}

/// Depth in millimetres, clamped to 0..=65535 (so 65.5 m at most).
pub fn write_depth_mm(
    path: &Path,
    width: u32,
    height: u32,
    depth_m: &[f32],
) -> std::io::Result<()> {
    write_gray16(
        path,
        width,
        height,
        depth_m
            .iter()
            .map(|d| (d * 1000.0).round().clamp(0.0, 65535.0) as u16),
    )
}

/// Segmentation ids as 16-bit grey levels (ids above 65535 are clamped).
pub fn write_segmentation(
    path: &Path,
    width: u32,
    height: u32,
    ids: &[u32],
) -> std::io::Result<()> {
    write_gray16(
        path,
        width,
        height,
        ids.iter().map(|id| (*id).min(65535) as u16),
    )
}

/// 16-bit greyscale, big-endian as PNG requires.
fn write_gray16(
    path: &Path,
    width: u32,
    height: u32,
    values: impl Iterator<Item = u16>,
) -> std::io::Result<()> {
    let bytes: Vec<u8> = values.flat_map(u16::to_be_bytes).collect();
    write(
        path,
        width,
        height,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &bytes,
    )
}

/// Reads an 8-bit RGB or RGBA PNG as (width, height, RGB bytes).
pub fn read_rgb(path: &Path) -> std::io::Result<(u32, u32, Vec<u8>)> {
    let decoder = png::Decoder::new(std::io::BufReader::new(File::open(path)?));
    let mut reader = decoder.read_info().map_err(std::io::Error::other)?;
    let mut buffer = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader
        .next_frame(&mut buffer)
        .map_err(std::io::Error::other)?;
    let data = &buffer[..info.buffer_size()];
    let rgb = match info.color_type {
        png::ColorType::Rgb => data.to_vec(),
        png::ColorType::Rgba => data
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        other => {
            return Err(std::io::Error::other(format!(
                "{} is {other:?}, not RGB",
                path.display()
            )))
        }
    };
    Ok((info.width, info.height, rgb))
}
