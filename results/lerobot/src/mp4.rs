//! Just enough ISO-BMFF to read a video track's samples: where each one is in the file, and its
//! decode time. LeRobot's MP4s (ffmpeg's, or this crate's) keep one video track and no B-frame
//! reordering for AV1, so the decode time is the presentation time.

use std::path::Path;

pub struct Sample {
    pub offset: u64,
    pub size: u32,
    /// Seconds from the start of the track.
    pub time: f64,
}

pub struct Track {
    /// The four-character code of the sample entry (`av01`, `avc1`, ...).
    pub codec: String,
    pub samples: Vec<Sample>,
    /// The whole file, which the samples point into.
    pub file: Vec<u8>,
}

impl Track {
    pub fn sample(&self, sample: &Sample) -> &[u8] {
        &self.file[sample.offset as usize..sample.offset as usize + sample.size as usize]
    }
}

fn be32(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at + 4)
        .map(|s| u32::from_be_bytes(s.try_into().unwrap()))
}

fn be64(b: &[u8], at: usize) -> Option<u64> {
    b.get(at..at + 8)
        .map(|s| u64::from_be_bytes(s.try_into().unwrap()))
}

/// The boxes directly inside `data`: (type, body).
fn boxes(data: &[u8]) -> Vec<([u8; 4], &[u8])> {
    let mut out = Vec::new();
    let mut at = 0usize;
    while at + 8 <= data.len() {
        let size = be32(data, at).unwrap() as u64;
        let kind: [u8; 4] = data[at + 4..at + 8].try_into().unwrap();
        let (header, size) = match size {
            1 => match be64(data, at + 8) {
                Some(large) => (16, large),
                None => break,
            },
            0 => (8, (data.len() - at) as u64),
            n => (8, n),
        };
        if size < header as u64 || at as u64 + size > data.len() as u64 {
            break;
        }
        out.push((kind, &data[at + header..at + size as usize]));
        at += size as usize;
    }
    out
}

fn child<'a>(data: &'a [u8], kind: &[u8; 4]) -> Option<&'a [u8]> {
    boxes(data)
        .into_iter()
        .find(|(k, _)| k == kind)
        .map(|(_, b)| b)
}

/// A full box's entries after its version/flags word and entry count.
fn entries(body: &[u8]) -> (u32, &[u8]) {
    (be32(body, 4).unwrap_or(0), body.get(8..).unwrap_or(&[]))
}

/// The first video track of the MP4 file at `path`.
pub fn video_track(path: &Path) -> Result<Track, String> {
    let file = std::fs::read(path).map_err(|e| e.to_string())?;
    let moov = child(&file, b"moov").ok_or("no moov box")?;
    for (kind, trak) in boxes(moov) {
        if &kind != b"trak" {
            continue;
        }
        let mdia = child(trak, b"mdia").ok_or("a track without mdia")?;
        let handler = child(mdia, b"hdlr").and_then(|h| h.get(8..12));
        if handler != Some(b"vide") {
            continue;
        }
        let (codec, samples) = read_track(&file, mdia).map_err(|e| format!("video track: {e}"))?;
        return Ok(Track {
            codec,
            samples,
            file,
        });
    }
    Err("no video track".into())
}

fn read_track(file: &[u8], mdia: &[u8]) -> Result<(String, Vec<Sample>), String> {
    let mdhd = child(mdia, b"mdhd").ok_or("no mdhd")?;
    let timescale = match mdhd.first() {
        Some(1) => be32(mdhd, 20),
        _ => be32(mdhd, 12),
    }
    .filter(|&t| t > 0)
    .ok_or("no timescale")? as f64;
    let stbl = child(mdia, b"minf")
        .and_then(|m| child(m, b"stbl"))
        .ok_or("no sample table")?;
    let stsd = child(stbl, b"stsd").ok_or("no stsd")?;
    let codec = stsd
        .get(12..16)
        .map(|c| String::from_utf8_lossy(c).into_owned())
        .ok_or("no sample entry")?;
    let stsz = child(stbl, b"stsz").ok_or("no stsz")?;
    let uniform = be32(stsz, 4).ok_or("short stsz")?;
    let count = be32(stsz, 8).ok_or("short stsz")? as usize;
    // Every sample takes at least a byte of the file: a larger count is a corrupt table, and
    // must not size an allocation.
    if count > file.len() {
        return Err(format!(
            "stsz claims {count} samples in a {}-byte file",
            file.len()
        ));
    }
    let sizes: Vec<u32> = match uniform {
        0 => (0..count)
            .map(|i| be32(stsz, 12 + 4 * i).ok_or("short stsz"))
            .collect::<Result<_, _>>()?,
        n => vec![n; count],
    };
    let chunk_offsets: Vec<u64> = if let Some(stco) = child(stbl, b"stco") {
        let (n, e) = entries(stco);
        (0..n as usize)
            .map(|i| be32(e, 4 * i).map(u64::from).ok_or("short stco"))
            .collect::<Result<_, _>>()?
    } else {
        let co64 = child(stbl, b"co64").ok_or("no chunk offsets")?;
        let (n, e) = entries(co64);
        (0..n as usize)
            .map(|i| be64(e, 8 * i).ok_or("short co64"))
            .collect::<Result<_, _>>()?
    };
    // Sample-to-chunk runs: (first chunk, samples per chunk), 1-based chunks.
    let (n, e) = entries(child(stbl, b"stsc").ok_or("no stsc")?);
    let runs: Vec<(u32, u32)> = (0..n as usize)
        .map(|i| Some((be32(e, 12 * i)?, be32(e, 12 * i + 4)?)))
        .collect::<Option<_>>()
        .ok_or("short stsc")?;
    let (n, e) = entries(child(stbl, b"stts").ok_or("no stts")?);
    let deltas: Vec<(u32, u32)> = (0..n as usize)
        .map(|i| Some((be32(e, 8 * i)?, be32(e, 8 * i + 4)?)))
        .collect::<Option<_>>()
        .ok_or("short stts")?;
    let mut times = Vec::with_capacity(count);
    let mut t = 0u64;
    'runs: for (samples, delta) in deltas {
        for _ in 0..samples {
            if times.len() == count {
                break 'runs;
            }
            times.push(t as f64 / timescale);
            t += delta as u64;
        }
    }
    let mut samples = Vec::with_capacity(count);
    let mut index = 0usize;
    for (c, &chunk_offset) in chunk_offsets.iter().enumerate() {
        let chunk = c as u32 + 1;
        let per_chunk = runs
            .iter()
            .rev()
            .find(|(first, _)| *first <= chunk)
            .map_or(0, |r| r.1);
        let mut offset = chunk_offset;
        for _ in 0..per_chunk {
            if index >= count {
                break;
            }
            let size = sizes[index];
            if offset + size as u64 > file.len() as u64 {
                return Err(format!("sample {index} lies past the end of the file"));
            }
            let time = *times.get(index).ok_or("fewer times than samples")?;
            samples.push(Sample { offset, size, time });
            offset += size as u64;
            index += 1;
        }
    }
    if samples.len() != count {
        return Err(format!("{} of {count} samples placed", samples.len()));
    }
    Ok((codec, samples))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::Image;
    use crate::video::Av1File;

    /// A small xorshift, so the cases are the same on every run.
    fn next(state: &mut u64) -> u64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        *state
    }

    #[test]
    fn encodes_odd_sizes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("odd.mp4");
        let mut file = Av1File::create(&path, 17, 20, (100, 10, 2)).unwrap();
        let images: Vec<Image> = (0..3)
            .map(|i| Image {
                png: Vec::new(),
                rgb: vec![(i * 60) as u8; 17 * 17 * 3],
            })
            .collect();
        file.append(&images).unwrap();
        file.finish().unwrap();
        assert_eq!(video_track(&path).unwrap().samples.len(), 3);
    }

    #[test]
    fn reads_its_own_files_and_survives_corrupt_ones() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v.mp4");
        let mut file = Av1File::create(&path, 16, 20, (100, 10, 2)).unwrap();
        let images: Vec<Image> = (0..5)
            .map(|i| Image {
                png: Vec::new(),
                rgb: vec![(i * 40) as u8; 16 * 16 * 3],
            })
            .collect();
        file.append(&images).unwrap();
        file.finish().unwrap();
        let track = video_track(&path).unwrap();
        assert_eq!(track.codec, "av01");
        let times: Vec<f64> = track.samples.iter().map(|s| s.time).collect();
        assert_eq!(times, [0.0, 0.05, 0.1, 0.15, 0.2]);

        // Mutations of the valid file and random bytes: an error or a track, never a panic or
        // an allocation sized by a corrupt count.
        let original = std::fs::read(&path).unwrap();
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let corrupt = dir.path().join("c.mp4");
        for case in 0..3000 {
            let mut bytes = original.clone();
            if case % 10 == 9 {
                let n = (next(&mut state) % 512) as usize;
                bytes = (0..n).map(|_| next(&mut state) as u8).collect();
            } else {
                for _ in 0..1 + next(&mut state) % 4 {
                    let at = (next(&mut state) as usize) % bytes.len();
                    bytes[at] = match next(&mut state) % 3 {
                        0 => 0xff,
                        1 => 0,
                        _ => next(&mut state) as u8,
                    };
                }
                if case % 7 == 0 {
                    bytes.truncate((next(&mut state) as usize) % bytes.len());
                }
            }
            std::fs::write(&corrupt, &bytes).unwrap();
            if let Ok(track) = video_track(&corrupt) {
                for sample in &track.samples {
                    assert!(track.sample(sample).len() == sample.size as usize);
                }
            }
        }
    }
}
