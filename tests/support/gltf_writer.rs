//! A tiny glTF writer for tests: JSON by hand, one buffer, plus GLB framing and flat PNGs.
//! Shared by the glTF test files (each includes it with `#[path]`).
#![allow(dead_code)] // each test binary uses a different part of this module

#[derive(Default)]
pub struct Writer {
    pub bin: Vec<u8>,
    pub views: Vec<String>,
    pub accessors: Vec<String>,
}

impl Writer {
    pub fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        let stride = stride.map_or(String::new(), |s| format!(",\"byteStride\":{s}"));
        self.views.push(format!(
            "{{\"buffer\":0,\"byteOffset\":{offset},\"byteLength\":{}{stride}}}",
            bytes.len()
        ));
        self.views.len() - 1
    }

    pub fn floats<const N: usize>(&mut self, data: &[[f32; N]], type_: &str) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let view = self.view(&bytes, None);
        let bounds = if type_ == "VEC3" {
            let lo: Vec<String> = (0..N)
                .map(|c| {
                    data.iter()
                        .map(|v| v[c])
                        .fold(f32::MAX, f32::min)
                        .to_string()
                })
                .collect();
            let hi: Vec<String> = (0..N)
                .map(|c| {
                    data.iter()
                        .map(|v| v[c])
                        .fold(f32::MIN, f32::max)
                        .to_string()
                })
                .collect();
            format!(",\"min\":[{}],\"max\":[{}]", lo.join(","), hi.join(","))
        } else {
            String::new()
        };
        self.accessors.push(format!(
            "{{\"bufferView\":{view},\"componentType\":5126,\"count\":{},\"type\":\"{type_}\"{bounds}}}",
            data.len()
        ));
        self.accessors.len() - 1
    }

    /// `data` (each component in 0..=1) as normalized unsigned bytes (`component_type` 5121) or
    /// shorts (5123), `round(v · max)`: [`Writer::ints`] of those values.
    pub fn unorm<const N: usize>(
        &mut self,
        data: &[[f32; N]],
        type_: &str,
        component_type: u32,
    ) -> usize {
        let max = if component_type == 5121 {
            255.0
        } else {
            65535.0
        };
        let ints: Vec<[i32; N]> = data
            .iter()
            .map(|v| v.map(|c| (c * max).round() as i32))
            .collect();
        self.ints(&ints, type_, component_type, true)
    }

    /// `data` as 8- or 16-bit integers of `component_type` (5120 byte, 5121 unsigned byte,
    /// 5122 short, 5123 unsigned short), each value stored as it is (the caller keeps them in
    /// range), the accessor `normalized` as asked (KHR_mesh_quantization's forms); elements
    /// padded to a multiple of 4 bytes, glTF's rule for vertex attributes (a `byteStride` says
    /// so where the element is shorter); a VEC3's bounds, as POSITION needs them, in the stored
    /// values.
    pub fn ints<const N: usize>(
        &mut self,
        data: &[[i32; N]],
        type_: &str,
        component_type: u32,
        normalized: bool,
    ) -> usize {
        let size = if matches!(component_type, 5120 | 5121) {
            1
        } else {
            2
        };
        let element = N * size;
        let stride = element.next_multiple_of(4);
        let mut bytes = Vec::new();
        for v in data {
            for &c in v {
                bytes.extend_from_slice(&c.to_le_bytes()[..size]);
            }
            bytes.resize(bytes.len() + stride - element, 0);
        }
        let view = self.view(&bytes, (stride != element).then_some(stride));
        let bounds = if type_ == "VEC3" {
            let bound = |pick: fn(i32, i32) -> i32| {
                (0..N)
                    .map(|c| data.iter().map(|v| v[c]).reduce(pick).unwrap().to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            };
            format!(
                ",\"min\":[{}],\"max\":[{}]",
                bound(i32::min),
                bound(i32::max)
            )
        } else {
            String::new()
        };
        self.accessors.push(format!(
            "{{\"bufferView\":{view},\"componentType\":{component_type},\"normalized\":{normalized},\"count\":{},\"type\":\"{type_}\"{bounds}}}",
            data.len()
        ));
        self.accessors.len() - 1
    }

    pub fn indices(&mut self, data: &[u16]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        self.accessors.push(format!(
            "{{\"bufferView\":{view},\"componentType\":5123,\"count\":{},\"type\":\"SCALAR\"}}",
            data.len()
        ));
        self.accessors.len() - 1
    }

    /// The JSON document; `rest` holds the other top-level members (meshes, nodes, ...).
    pub fn json(&self, buffer_uri: Option<&str>, rest: &str) -> String {
        let uri = buffer_uri.map_or(String::new(), |u| format!(",\"uri\":\"{u}\""));
        format!(
            "{{\"asset\":{{\"version\":\"2.0\"}},\"buffers\":[{{\"byteLength\":{}{uri}}}],\
             \"bufferViews\":[{}],\"accessors\":[{}],{rest}}}",
            self.bin.len(),
            self.views.join(","),
            self.accessors.join(",")
        )
    }

    pub fn glb(&self, rest: &str) -> Vec<u8> {
        glb(self.json(None, rest).as_bytes(), &self.bin)
    }
}

pub fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |v: &[u8], fill: u8| {
        let mut v = v.to_vec();
        while !v.len().is_multiple_of(4) {
            v.push(fill);
        }
        v
    };
    let (json, bin) = (pad(json, b' '), pad(bin, 0));
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((28 + json.len() + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x004E_4942u32.to_le_bytes());
    out.extend_from_slice(&bin);
    out
}

pub fn png(width: u32, height: u32, rgb: [u8; 3]) -> Vec<u8> {
    let image = image::RgbImage::from_pixel(width, height, image::Rgb(rgb));
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .expect("encode png");
    bytes
}
