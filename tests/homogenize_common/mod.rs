//! Shared by the homogenization studies: reading fedem's own VTK frames (the `.pvd` index and
//! the binary `.vtu` point data `meshes::vtk` writes: base64, a little-endian u64 byte count,
//! then the values); the band and crack rules are `micro_dem::homogenize::locate`'s.
#![allow(dead_code)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The (time, file) entries of a `.pvd` collection, in order.
pub fn pvd(path: &Path) -> Vec<(f64, PathBuf)> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let dir = path.parent().unwrap();
    text.lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|l| {
            let attr = |name: &str| {
                let k = format!("{name}=\"");
                let s = l.find(&k).unwrap() + k.len();
                let e = s + l[s..].find('"').unwrap();
                l[s..e].to_string()
            };
            (attr("timestep").parse().unwrap(), dir.join(attr("file")))
        })
        .collect()
}

fn b64(s: &str) -> Vec<u8> {
    let val = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a' + 26) as u32,
            b'0'..=b'9' => (c - b'0' + 52) as u32,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("not base64: {c}"),
        }
    };
    let bytes: Vec<u8> = s.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let pad = chunk.iter().filter(|&&c| c == b'=').count();
        let mut n = 0u32;
        for (k, &c) in chunk.iter().enumerate() {
            n |= if c == b'=' { 0 } else { val(c) } << (18 - 6 * k);
        }
        let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&b[..3 - pad]);
    }
    out
}

/// One frame: the Float64 arrays by name (`points` for the point coordinates, 3 per point),
/// with their number of components.
pub struct Frame {
    pub arrays: HashMap<String, (usize, Vec<f64>)>,
}

impl Frame {
    pub fn read(path: &Path) -> Frame {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut arrays = HashMap::new();
        let mut rest = text.as_str();
        let mut in_points = false;
        while let Some(p) = rest.find('<') {
            rest = &rest[p..];
            if rest.starts_with("<Points>") {
                in_points = true;
            } else if rest.starts_with("</Points>") {
                in_points = false;
            }
            if rest.starts_with("<DataArray") {
                let close = rest.find('>').unwrap();
                let head = &rest[..close];
                let attr = |name: &str| {
                    let k = format!(" {name}=\"");
                    head.find(&k).map(|s| {
                        let s = s + k.len();
                        head[s..s + head[s..].find('"').unwrap()].to_string()
                    })
                };
                let end = rest.find("</DataArray>").unwrap();
                let body = &rest[close + 1..end];
                if attr("type").as_deref() == Some("Float64")
                    && attr("format").as_deref() == Some("binary")
                {
                    let raw = b64(body);
                    let n = u64::from_le_bytes(raw[..8].try_into().unwrap()) as usize;
                    let v: Vec<f64> = raw[8..8 + n]
                        .chunks(8)
                        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                        .collect();
                    let nc: usize = attr("NumberOfComponents").map_or(1, |s| s.parse().unwrap());
                    let name = if in_points {
                        "points".to_string()
                    } else {
                        attr("Name").unwrap_or_default()
                    };
                    arrays.insert(name, (nc, v));
                }
                rest = &rest[end..];
            } else {
                rest = &rest[1..];
            }
        }
        Frame { arrays }
    }

    /// Array `name`, `(components, values)`.
    pub fn get(&self, name: &str) -> &(usize, Vec<f64>) {
        self.arrays
            .get(name)
            .unwrap_or_else(|| panic!("no array {name}"))
    }

    /// Component `k` of every entry of `name`.
    pub fn comp(&self, name: &str, k: usize) -> Vec<f64> {
        let (nc, v) = self.get(name);
        v.chunks(*nc).map(|c| c[k]).collect()
    }

    /// The points' (x, y).
    pub fn xy(&self) -> Vec<[f64; 2]> {
        let (nc, v) = self.get("points");
        v.chunks(*nc).map(|c| [c[0], c[1]]).collect()
    }
}
