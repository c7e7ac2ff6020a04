//! Flat numeric arrays of a leaves file: a JSON list of numbers, or the array's
//! little-endian bytes in base64, `{"dtype": "float64", "base64": "..."}`. The bridge
//! writes the packed form: decimal text of a million triangles' points took it 1.7 s to
//! write, and the engine about as long to read (`docs/formats.md`).

use std::fmt;
use std::marker::PhantomData;

use base64::Engine as _;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};

/// An element type of a packed array.
pub trait Element: Sized + de::DeserializeOwned {
    /// The one `dtype` this element is packed as.
    const DTYPE: &'static str;
    /// Bytes per element.
    const SIZE: usize;
    /// One element from its little-endian bytes.
    fn from_le(bytes: &[u8]) -> Self;
}

impl Element for f64 {
    const DTYPE: &'static str = "float64";
    const SIZE: usize = 8;
    fn from_le(b: &[u8]) -> f64 {
        f64::from_le_bytes(b.try_into().expect("chunks of SIZE"))
    }
}

impl Element for u64 {
    const DTYPE: &'static str = "uint32";
    const SIZE: usize = 4;
    fn from_le(b: &[u8]) -> u64 {
        u64::from(u32::from_le_bytes(b.try_into().expect("chunks of SIZE")))
    }
}

/// `deserialize_with` for a flat array in either form.
pub fn array<'de, D: Deserializer<'de>, T: Element>(d: D) -> Result<Vec<T>, D::Error> {
    d.deserialize_any(ArrayVisitor(PhantomData))
}

struct ArrayVisitor<T>(PhantomData<T>);

impl<'de, T: Element> Visitor<'de> for ArrayVisitor<T> {
    type Value = Vec<T>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a list of numbers or {{\"dtype\": \"{}\", \"base64\": ...}}", T::DTYPE)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
        let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0));
        while let Some(v) = seq.next_element()? {
            out.push(v);
        }
        Ok(out)
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Vec<T>, A::Error> {
        let (mut dtype, mut text): (Option<String>, Option<String>) = (None, None);
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "dtype" => dtype = Some(map.next_value()?),
                "base64" => text = Some(map.next_value()?),
                other => return Err(de::Error::unknown_field(other, &["dtype", "base64"])),
            }
        }
        let dtype = dtype.ok_or_else(|| de::Error::missing_field("dtype"))?;
        if dtype != T::DTYPE {
            return Err(de::Error::custom(format!("dtype {dtype:?} is not {:?}", T::DTYPE)));
        }
        let text = text.ok_or_else(|| de::Error::missing_field("base64"))?;
        let bytes =
            base64::engine::general_purpose::STANDARD.decode(text).map_err(|e| de::Error::custom(format!("base64: {e}")))?;
        if bytes.len() % T::SIZE != 0 {
            return Err(de::Error::custom(format!("{} bytes are not a whole number of {dtype} values", bytes.len())));
        }
        Ok(bytes.chunks_exact(T::SIZE).map(T::from_le).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize)]
    struct Doc {
        #[serde(deserialize_with = "array")]
        points: Vec<f64>,
        #[serde(deserialize_with = "array")]
        triangles: Vec<u64>,
    }

    #[test]
    fn packed_and_listed_arrays_read_the_same() {
        // 1.5, -2.0 as little-endian float64; 0, 1, 70000 as little-endian uint32.
        let b64 = |bytes: &[u8]| base64::engine::general_purpose::STANDARD.encode(bytes);
        let floats: Vec<u8> = [1.5f64, -2.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let ints: Vec<u8> = [0u32, 1, 70000].iter().flat_map(|v| v.to_le_bytes()).collect();
        let packed = format!(
            r#"{{"points": {{"dtype": "float64", "base64": "{}"}}, "triangles": {{"base64": "{}", "dtype": "uint32"}}}}"#,
            b64(&floats),
            b64(&ints)
        );
        let listed = r#"{"points": [1.5, -2.0], "triangles": [0, 1, 70000]}"#;
        for text in [packed.as_str(), listed] {
            let d: Doc = serde_json::from_str(text).unwrap();
            assert_eq!((d.points, d.triangles), (vec![1.5, -2.0], vec![0, 1, 70000]));
        }
    }

    #[test]
    fn a_wrong_dtype_or_length_or_encoding_is_refused_by_name() {
        let err = |text: &str| serde_json::from_str::<Doc>(text).err().expect("refused").to_string();
        let doc = |points: &str| format!(r#"{{"points": {points}, "triangles": []}}"#);
        assert!(err(&doc(r#"{"dtype": "float32", "base64": ""}"#)).contains(r#"dtype "float32" is not "float64""#));
        assert!(err(&doc(r#"{"dtype": "float64", "base64": "AAAA"}"#)).contains("3 bytes are not a whole number"));
        assert!(err(&doc(r#"{"dtype": "float64", "base64": "**"}"#)).contains("base64:"));
        assert!(err(&doc(r#"{"dtype": "float64"}"#)).contains("missing field `base64`"));
        assert!(err(&doc(r#""text""#)).contains("a list of numbers or"));
    }
}
