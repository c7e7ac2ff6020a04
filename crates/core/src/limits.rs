//! Per-file limits: how big a scene may be and how much memory its parse may take, so one
//! hostile or unexpectedly large file stops early with a clear message instead of taking
//! the machine. The bridge enforces the counts while it reads (it stops at the first mesh
//! over a cap); the engine checks them again on any leaves file, and its candidate
//! generator and DP account for their own memory against `max_memory`.

use crate::scene::Scene;

/// The limits of one file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Limits {
    /// Meshes (leaves, point instances included).
    pub max_meshes: usize,
    /// Triangles over all meshes.
    pub max_triangles: usize,
    /// Instances of all point instancers together.
    pub max_instances: usize,
    /// Depth of the prim hierarchy.
    pub max_depth: usize,
    /// Bytes the parse may hold in its own structures.
    pub max_memory: usize,
}

/// One GiB.
pub const GIB: usize = 1 << 30;

impl Default for Limits {
    /// Sized for the parser as it stands: 500 scattered meshes take about 5 GB and 4 minutes
    /// (docs/algorithm.md, "Limits"), so a file over 1,000 meshes is refused before work
    /// starts rather than run for an hour.
    fn default() -> Self {
        Limits { max_meshes: 1_000, max_triangles: 5_000_000, max_instances: 10_000, max_depth: 256, max_memory: 4 * GIB }
    }
}

/// A limit a file exceeds.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what} over the limit of {limit} (raise it with {flag})")]
pub struct OverLimit {
    /// What was counted, with the count: "1,200 meshes".
    pub what: String,
    /// The limit, as written.
    pub limit: String,
    /// The option that raises it.
    pub flag: &'static str,
}

impl Limits {
    /// The caps the bridge applies while reading a stage, as its flags take them.
    pub fn bridge_flags(&self) -> [(&'static str, usize); 4] {
        [
            ("--max-meshes", self.max_meshes),
            ("--max-triangles", self.max_triangles),
            ("--max-instances", self.max_instances),
            ("--max-depth", self.max_depth),
        ]
    }

    /// Every limit as the CLI's flags take them (`--max-meshes=1000`, …).
    pub fn flags(&self) -> Vec<String> {
        let memory = ("--max-memory", self.max_memory);
        self.bridge_flags().into_iter().chain([memory]).map(|(flag, n)| format!("{flag}={n}")).collect()
    }

    /// Checks a scene's mesh and triangle counts.
    pub fn check_scene(&self, scene: &Scene) -> Result<(), OverLimit> {
        let meshes = scene.leaves.len();
        if meshes > self.max_meshes {
            return Err(OverLimit {
                what: format!("{} meshes", thousands(meshes)),
                limit: thousands(self.max_meshes),
                flag: "--max-meshes",
            });
        }
        let triangles: usize = scene.leaves.iter().map(|l| l.mesh.triangles.len()).sum();
        if triangles > self.max_triangles {
            return Err(OverLimit {
                what: format!("{} triangles", thousands(triangles)),
                limit: thousands(self.max_triangles),
                flag: "--max-triangles",
            });
        }
        Ok(())
    }
}

/// Reads a byte count: a number with an optional K, M, G or T suffix (powers of 1024,
/// an optional trailing `B` or `iB`): `4G`, `512MiB`, `1500000000`.
pub fn parse_bytes(text: &str) -> Result<usize, String> {
    let t = text.trim();
    let upper = t.to_ascii_uppercase();
    let body = upper.strip_suffix("IB").or_else(|| upper.strip_suffix('B')).unwrap_or(&upper);
    let (number, scale) = match body.chars().last() {
        Some('K') => (&body[..body.len() - 1], 1u64 << 10),
        Some('M') => (&body[..body.len() - 1], 1 << 20),
        Some('G') => (&body[..body.len() - 1], 1 << 30),
        Some('T') => (&body[..body.len() - 1], 1 << 40),
        _ => (body, 1),
    };
    let value: f64 = number.trim().parse().map_err(|_| format!("{text:?} is not a size (examples: 4G, 512M, 2000000000)"))?;
    let bytes = value * scale as f64;
    if !bytes.is_finite() || bytes < 1.0 || bytes > usize::MAX as f64 {
        return Err(format!("{text:?} is not a positive size"));
    }
    Ok(bytes as usize)
}

/// A byte count for people: `4.0 GiB`, `512 MiB`, `900 B`.
pub fn format_bytes(bytes: usize) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    let mut value = bytes as f64;
    if value < 1024.0 {
        return format!("{bytes} B");
    }
    let mut unit = 0;
    value /= 1024.0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if value < 10.0 {
        format!("{value:.1} {}", UNITS[unit])
    } else {
        format!("{value:.0} {}", UNITS[unit])
    }
}

/// A count with thousands separators: `12,000`.
pub fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, ch) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_with_binary_suffixes() {
        assert_eq!(parse_bytes("4G"), Ok(4 << 30));
        assert_eq!(parse_bytes("512MiB"), Ok(512 << 20));
        assert_eq!(parse_bytes("1.5k"), Ok(1536));
        assert_eq!(parse_bytes("2000000000"), Ok(2_000_000_000));
        assert_eq!(parse_bytes("10 GB"), Ok(10 << 30));
        for bad in ["", "G", "-1G", "0", "lots", "1e400", "NaN"] {
            assert!(parse_bytes(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn sizes_and_counts_print_for_people() {
        assert_eq!(format_bytes(900), "900 B");
        assert_eq!(format_bytes(4 << 30), "4.0 GiB");
        assert_eq!(format_bytes(600 << 20), "600 MiB");
        assert_eq!(thousands(0), "0");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1000), "1,000");
        assert_eq!(thousands(12_345_678), "12,345,678");
    }
}
