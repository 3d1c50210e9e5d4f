//! openpi's msgpack-numpy encoding (`openpi_client/msgpack_numpy.py`): an ndarray is a map whose
//! keys are msgpack *binary* strings `__ndarray__` (true), `data` (the C-order bytes), `dtype`
//! (numpy's `dtype.str`, e.g. `<f4`, `|u1`) and `shape`; other keys are ordinary strings. Decoding
//! is lenient: str keys are accepted too.

use rmpv::Value;

/// A decoded ndarray, its values widened to f64.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    pub shape: Vec<usize>,
    pub dtype: String,
    pub values: Vec<f64>,
}

fn bin(key: &str) -> Value {
    Value::Binary(key.as_bytes().to_vec())
}

fn ndarray(data: Vec<u8>, dtype: &str, shape: &[usize]) -> Value {
    Value::Map(vec![
        (bin("__ndarray__"), Value::Boolean(true)),
        (bin("data"), Value::Binary(data)),
        (bin("dtype"), Value::String(dtype.into())),
        (
            bin("shape"),
            Value::Array(shape.iter().map(|&n| Value::from(n as u64)).collect()),
        ),
    ])
}

/// A uint8 array (images: HWC).
pub fn u8_array(data: &[u8], shape: &[usize]) -> Value {
    ndarray(data.to_vec(), "|u1", shape)
}

/// A float32 array.
pub fn f32_array(values: &[f64], shape: &[usize]) -> Value {
    let bytes = values
        .iter()
        .flat_map(|&v| (v as f32).to_le_bytes())
        .collect();
    ndarray(bytes, "<f4", shape)
}

fn key_is(key: &Value, name: &str) -> bool {
    match key {
        Value::Binary(b) => b == name.as_bytes(),
        Value::String(s) => s.as_str() == Some(name),
        _ => false,
    }
}

fn field<'a>(map: &'a [(Value, Value)], name: &str) -> Option<&'a Value> {
    map.iter().find(|(k, _)| key_is(k, name)).map(|(_, v)| v)
}

/// The value under the str key `name` of a top-level map.
pub fn get<'a>(value: &'a Value, name: &str) -> Option<&'a Value> {
    value.as_map().and_then(|m| field(m, name))
}

/// Decodes an ndarray map; the error says what is wrong with it.
pub fn decode_array(value: &Value) -> Result<Array, String> {
    let map = value
        .as_map()
        .filter(|m| field(m, "__ndarray__").is_some())
        .ok_or("not a numpy array (no __ndarray__ key)")?;
    let dtype = field(map, "dtype")
        .and_then(Value::as_str)
        .ok_or("an array without a dtype string")?
        .to_string();
    let shape: Vec<usize> = field(map, "shape")
        .and_then(Value::as_array)
        .ok_or("an array without a shape")?
        .iter()
        .map(|v| v.as_u64().map(|n| n as usize))
        .collect::<Option<_>>()
        .ok_or("a shape with a non-integer")?;
    let data = match field(map, "data") {
        Some(Value::Binary(b)) => b.as_slice(),
        _ => return Err("an array without binary data".into()),
    };
    let (size, read): (usize, fn(&[u8]) -> f64) = match dtype.as_str() {
        "<f4" => (4, |b| f32::from_le_bytes(b.try_into().unwrap()) as f64),
        "<f8" => (8, |b| f64::from_le_bytes(b.try_into().unwrap())),
        "<f2" => (2, |b| {
            half_to_f64(u16::from_le_bytes(b.try_into().unwrap()))
        }),
        "<i4" => (4, |b| i32::from_le_bytes(b.try_into().unwrap()) as f64),
        "<i8" => (8, |b| i64::from_le_bytes(b.try_into().unwrap()) as f64),
        "|u1" => (1, |b| b[0] as f64),
        other => {
            return Err(format!(
                "dtype {other} is not supported (use float32 or float64)"
            ))
        }
    };
    let bytes = shape
        .iter()
        .try_fold(size, |total, &n| total.checked_mul(n))
        .ok_or_else(|| format!("shape {shape:?} is too large"))?;
    if data.len() != bytes {
        return Err(format!(
            "{} bytes of data for shape {shape:?} of {dtype}",
            data.len()
        ));
    }
    Ok(Array {
        values: data.chunks_exact(size).map(read).collect(),
        shape,
        dtype,
    })
}

fn half_to_f64(h: u16) -> f64 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = ((h >> 10) & 0x1f) as i32;
    let fraction = (h & 0x3ff) as f64;
    match exponent {
        0 => sign * fraction * 2f64.powi(-24),
        31 if fraction == 0.0 => sign * f64::INFINITY,
        31 => f64::NAN,
        e => sign * (1.0 + fraction / 1024.0) * 2f64.powi(e - 15),
    }
}

pub fn encode(value: &Value) -> Vec<u8> {
    let mut out = Vec::new();
    rmpv::encode::write_value(&mut out, value).expect("writing to a Vec cannot fail");
    out
}

pub fn decode(bytes: &[u8]) -> Result<Value, String> {
    let mut reader = bytes;
    let value =
        rmpv::decode::read_value(&mut reader).map_err(|e| format!("malformed msgpack: {e}"))?;
    if !reader.is_empty() {
        return Err(format!(
            "malformed msgpack: {} trailing bytes",
            reader.len()
        ));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_round_trip_through_msgpack() {
        let values = [0.5, -1.25, 3.0, 1e-3];
        let message = Value::Map(vec![
            (Value::String("state".into()), f32_array(&values, &[2, 2])),
            (
                Value::String("image".into()),
                u8_array(&[1, 2, 3, 4, 5, 6], &[1, 2, 3]),
            ),
        ]);
        let decoded = decode(&encode(&message)).unwrap();
        let state = decode_array(get(&decoded, "state").unwrap()).unwrap();
        assert_eq!(state.shape, [2, 2]);
        assert_eq!(state.dtype, "<f4");
        for (got, want) in state.values.iter().zip(values) {
            assert!((got - want).abs() < 1e-6);
        }
        let image = decode_array(get(&decoded, "image").unwrap()).unwrap();
        assert_eq!(
            (image.dtype.as_str(), image.shape.as_slice()),
            ("|u1", &[1, 2, 3][..])
        );
        assert_eq!(image.values, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn malformed_messages_are_errors_not_panics() {
        let bytes = encode(&Value::Map(vec![(
            Value::String("state".into()),
            f32_array(&[1.0, 2.0], &[2]),
        )]));
        for cut in 0..bytes.len() {
            let _ = decode(&bytes[..cut]);
        }
        assert!(decode(&bytes[..bytes.len() - 1]).is_err());
        // A shape that claims more values than the data holds.
        let lying = ndarray(vec![0; 8], "<f4", &[1 << 40]);
        assert!(decode_array(&lying).is_err());
        let overflowing = ndarray(vec![0; 8], "<f4", &[1 << 40, 1 << 40]);
        assert!(decode_array(&overflowing).is_err());
        assert!(decode_array(&Value::from(3)).is_err());
    }
}
