//! Persistence: a versioned, checksummed file holding the configuration and every component.
//!
//! Layout: `MAGIC` (8 bytes) · format version (u32 LE) · payload length (u64 LE) · payload
//! (bincode 2, serde, standard config) · FNV-1a 64 checksum of the payload (u64 LE).
//! Loading validates everything — header, length, checksum, configuration, dimensions, finite
//! values, symmetric positive-definite matrices, consistent log-determinants — and returns
//! [`IgmnError::CorruptModel`] for any defect; it never panics on a damaged file. All state that
//! influences later learning is saved, so save → load → learn equals never having saved, bit for bit.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::component::Component;
use crate::config::{
    AfterCreate, Engine, IgmnConfig, Kernel, Novelty, Parallelism, PdLoss, PosteriorForm,
    Reconstruction, Region, Removal, Spread, UpdateForm,
};
use crate::error::{IgmnError, Result};
use crate::linalg;
use crate::network::{Igmn, Stats};

/// First bytes of every model file.
pub(crate) const MAGIC: [u8; 8] = *b"IGMN-RS\0";
/// Current file format version (6: a δ per dimension in each region).
pub const FORMAT_VERSION: u32 = 6;
/// Format 5 (the model's notes; no per-dimension δ), still read.
const FORMAT_V5: u32 = 5;
/// Format 4 (initial spread, error regions, region δ, learning-rate floor; no notes), still
/// read.
const FORMAT_V4: u32 = 4;
/// Format 3 (before the options of version 4), still read.
const FORMAT_V3: u32 = 3;
/// Format 2 (before the variance floor), still read.
const FORMAT_V2: u32 = 2;
/// Largest payload accepted (guards allocation on a corrupt length field).
const MAX_PAYLOAD: u64 = 1 << 34;

#[derive(Serialize, Deserialize)]
struct ModelFile {
    config: IgmnConfig,
    components: Vec<Component>,
    next_id: u64,
    stats: Stats,
    notes: BTreeMap<String, String>,
}

/// Format 5: the current file with [`ConfigV5`] (no per-dimension δ).
#[derive(Deserialize)]
#[cfg_attr(test, derive(Serialize))]
struct ModelFileV5 {
    config: ConfigV5,
    components: Vec<Component>,
    next_id: u64,
    stats: Stats,
    notes: BTreeMap<String, String>,
}

impl From<ModelFileV5> for ModelFile {
    fn from(f: ModelFileV5) -> Self {
        ModelFile {
            config: f.config.into(),
            components: f.components,
            next_id: f.next_id,
            stats: f.stats,
            notes: f.notes,
        }
    }
}

/// Format 4: format 5 without the notes.
#[derive(Deserialize)]
#[cfg_attr(test, derive(Serialize))]
struct ModelFileV4 {
    config: ConfigV5,
    components: Vec<Component>,
    next_id: u64,
    stats: Stats,
}

impl From<ModelFileV4> for ModelFile {
    fn from(f: ModelFileV4) -> Self {
        ModelFile {
            config: f.config.into(),
            components: f.components,
            next_id: f.next_id,
            stats: f.stats,
            notes: BTreeMap::new(),
        }
    }
}

/// A region as formats 4 and 5 stored it (a region δ, no per-dimension δ).
#[derive(Deserialize)]
#[cfg_attr(test, derive(Serialize))]
struct RegionV5 {
    name: String,
    min: Vec<f64>,
    max: Vec<f64>,
    labels: Vec<String>,
    delta: Option<f64>,
}

impl From<RegionV5> for Region {
    fn from(r: RegionV5) -> Self {
        Region {
            delta: r.delta,
            ..Region::new(r.name, r.min, r.max).with_labels(r.labels)
        }
    }
}

/// The configuration as formats 4 and 5 stored it: [`IgmnConfig`] with [`RegionV5`]s.
#[derive(Deserialize)]
#[cfg_attr(test, derive(Serialize))]
struct ConfigV5 {
    regions: Vec<RegionV5>,
    delta: f64,
    spread: Spread,
    novelty: Novelty,
    reconstruction: Reconstruction,
    error_regions: Vec<String>,
    posterior: PosteriorForm,
    removal: Removal,
    v_min: Option<f64>,
    sp_min: Option<f64>,
    update_form: UpdateForm,
    after_create: AfterCreate,
    pd_loss: PdLoss,
    raw_densities: bool,
    engine: Engine,
    kernel: Kernel,
    parallelism: Parallelism,
    refresh_every: u32,
    variance_floor: f64,
    recency: f64,
}

/// `$ty` built from `$c`, a configuration of formats 4–6, with `$regions` as its regions and
/// every other field moved over: formats 4, 5 and 6 differ in their regions only.
macro_rules! config_with_regions {
    ($ty:ident, $c:ident, $regions:expr) => {
        $ty {
            regions: $regions,
            delta: $c.delta,
            spread: $c.spread,
            novelty: $c.novelty,
            reconstruction: $c.reconstruction,
            error_regions: $c.error_regions,
            posterior: $c.posterior,
            removal: $c.removal,
            v_min: $c.v_min,
            sp_min: $c.sp_min,
            update_form: $c.update_form,
            after_create: $c.after_create,
            pd_loss: $c.pd_loss,
            raw_densities: $c.raw_densities,
            engine: $c.engine,
            kernel: $c.kernel,
            parallelism: $c.parallelism,
            refresh_every: $c.refresh_every,
            variance_floor: $c.variance_floor,
            recency: $c.recency,
        }
    };
}

impl From<ConfigV5> for IgmnConfig {
    fn from(c: ConfigV5) -> Self {
        config_with_regions!(
            IgmnConfig,
            c,
            c.regions.into_iter().map(Region::from).collect()
        )
    }
}

/// A region as formats 2 and 3 stored it (no region δ).
#[derive(Deserialize)]
#[cfg_attr(test, derive(Serialize))]
struct RegionV3 {
    name: String,
    min: Vec<f64>,
    max: Vec<f64>,
    labels: Vec<String>,
}

impl From<RegionV3> for Region {
    fn from(r: RegionV3) -> Self {
        Region::new(r.name, r.min, r.max).with_labels(r.labels)
    }
}

/// The configuration as formats 2 and 3 stored it: no spread, error regions, region δ or
/// learning-rate floor, and (format 2) no variance floor.
#[derive(Deserialize)]
#[cfg_attr(test, derive(Serialize))]
struct ConfigV3 {
    regions: Vec<RegionV3>,
    delta: f64,
    novelty: Novelty,
    reconstruction: Reconstruction,
    posterior: PosteriorForm,
    removal: Removal,
    v_min: Option<f64>,
    sp_min: Option<f64>,
    update_form: UpdateForm,
    after_create: AfterCreate,
    pd_loss: PdLoss,
    raw_densities: bool,
    engine: Engine,
    kernel: Kernel,
    parallelism: Parallelism,
    refresh_every: u32,
}

/// Format 2: [`ConfigV3`] without the variance floor.
#[derive(Deserialize)]
#[cfg_attr(test, derive(Serialize))]
struct ModelFileV2 {
    config: ConfigV3,
    components: Vec<Component>,
    next_id: u64,
    stats: Stats,
}

/// Format 3: [`ConfigV3`] followed by the variance floor.
#[derive(Deserialize)]
#[cfg_attr(test, derive(Serialize))]
struct ModelFileV3 {
    config: ConfigV3,
    variance_floor: f64,
    components: Vec<Component>,
    next_id: u64,
    stats: Stats,
}

impl ConfigV3 {
    fn upgrade(self, variance_floor: f64) -> IgmnConfig {
        let c = self;
        IgmnConfig {
            regions: c.regions.into_iter().map(Region::from).collect(),
            delta: c.delta,
            spread: Spread::Range,
            novelty: c.novelty,
            reconstruction: c.reconstruction,
            error_regions: Vec::new(),
            posterior: c.posterior,
            removal: c.removal,
            v_min: c.v_min,
            sp_min: c.sp_min,
            update_form: c.update_form,
            after_create: c.after_create,
            pd_loss: c.pd_loss,
            raw_densities: c.raw_densities,
            engine: c.engine,
            kernel: c.kernel,
            parallelism: c.parallelism,
            refresh_every: c.refresh_every,
            variance_floor,
            recency: 0.0,
        }
    }
}

impl From<ModelFileV2> for ModelFile {
    fn from(f: ModelFileV2) -> Self {
        ModelFile {
            config: f.config.upgrade(0.0),
            components: f.components,
            next_id: f.next_id,
            stats: f.stats,
            notes: BTreeMap::new(),
        }
    }
}

impl From<ModelFileV3> for ModelFile {
    fn from(f: ModelFileV3) -> Self {
        ModelFile {
            config: f.config.upgrade(f.variance_floor),
            components: f.components,
            next_id: f.next_id,
            stats: f.stats,
            notes: BTreeMap::new(),
        }
    }
}

fn corrupt(msg: impl Into<String>) -> IgmnError {
    IgmnError::CorruptModel(msg.into())
}

pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl Igmn {
    /// Serialises the whole network into bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        // Pending rank-one updates are written into the saved matrices (the same arithmetic the
        // next learning step would use), so the file holds each true precision.
        let mut components = self.comps.clone();
        components.iter_mut().for_each(|c| c.materialize());
        let file = ModelFile {
            config: self.cfg.raw().clone(),
            components,
            next_id: self.next_id,
            stats: self.stats.clone(),
            notes: self.notes.clone(),
        };
        let payload = bincode::serde::encode_to_vec(&file, bincode::config::standard())
            .map_err(|e| IgmnError::Incompatible(format!("encoding the model: {e}")))?;
        let mut out = Vec::with_capacity(payload.len() + 28);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        out.extend_from_slice(&fnv1a(&payload).to_le_bytes());
        Ok(out)
    }

    /// Reads a network from bytes written by [`Igmn::to_bytes`], validating everything.
    pub fn from_bytes(bytes: &[u8]) -> Result<Igmn> {
        if bytes.len() < 20 {
            return Err(corrupt("file too short for the header"));
        }
        if bytes[..8] != MAGIC {
            return Err(corrupt("not an igmn-rs model (bad magic)"));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if ![FORMAT_V2, FORMAT_V3, FORMAT_V4, FORMAT_V5, FORMAT_VERSION].contains(&version) {
            return Err(corrupt(format!(
                "format version {version}, this build reads versions {FORMAT_V2} to {FORMAT_VERSION}"
            )));
        }
        let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        if len > MAX_PAYLOAD || (bytes.len() as u64) != 20 + len + 8 {
            return Err(corrupt(format!(
                "truncated or padded: header says {len} payload bytes, file has {}",
                bytes.len()
            )));
        }
        let payload = &bytes[20..20 + len as usize];
        let sum = u64::from_le_bytes(bytes[20 + len as usize..].try_into().expect("8 bytes"));
        if fnv1a(payload) != sum {
            return Err(corrupt("checksum mismatch"));
        }
        let cfg = bincode::config::standard();
        let decoding = |e| corrupt(format!("decoding: {e}"));
        let (file, used): (ModelFile, usize) = if version == FORMAT_V2 {
            let (f, used): (ModelFileV2, usize) =
                bincode::serde::decode_from_slice(payload, cfg).map_err(decoding)?;
            (f.into(), used)
        } else if version == FORMAT_V3 {
            let (f, used): (ModelFileV3, usize) =
                bincode::serde::decode_from_slice(payload, cfg).map_err(decoding)?;
            (f.into(), used)
        } else if version == FORMAT_V4 {
            let (f, used): (ModelFileV4, usize) =
                bincode::serde::decode_from_slice(payload, cfg).map_err(decoding)?;
            (f.into(), used)
        } else if version == FORMAT_V5 {
            let (f, used): (ModelFileV5, usize) =
                bincode::serde::decode_from_slice(payload, cfg).map_err(decoding)?;
            (f.into(), used)
        } else {
            bincode::serde::decode_from_slice(payload, cfg)
                .map_err(|e| corrupt(format!("decoding: {e}")))?
        };
        if used != payload.len() {
            return Err(corrupt("trailing bytes after the model"));
        }
        validate(file)
    }

    /// Writes the network to `path` atomically (temporary file in the same folder, then rename),
    /// so a failure never leaves a half-written model behind.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let bytes = self.to_bytes()?;
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
        let name = path.file_name().ok_or_else(|| {
            IgmnError::io(
                format!("writing {}", path.display()),
                std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path"),
            )
        })?;
        let tmp_name = format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id());
        let tmp = match dir {
            Some(d) => d.join(tmp_name),
            None => Path::new(&tmp_name).to_path_buf(),
        };
        let result = (|| -> std::io::Result<()> {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(&bytes)?;
            f.sync_all()?;
            std::fs::rename(&tmp, path)
        })();
        if let Err(e) = result {
            let _ = std::fs::remove_file(&tmp);
            return Err(IgmnError::io(format!("writing {}", path.display()), e));
        }
        Ok(())
    }

    /// Whether a file starts like a model file (its magic bytes), without reading it whole:
    /// false for a CSV or any other file, and for one that cannot be read. A file that passes
    /// may still be corrupt — [`Igmn::load`] checks the rest.
    pub fn is_model_file(path: impl AsRef<Path>) -> bool {
        use std::io::Read;
        let mut head = [0u8; 8];
        std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut head))
            .is_ok()
            && head == MAGIC
    }

    /// Reads a network from a file written by [`Igmn::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Igmn> {
        let path = path.as_ref();
        let bytes = std::fs::read(path)
            .map_err(|e| IgmnError::io(format!("reading {}", path.display()), e))?;
        Igmn::from_bytes(&bytes)
    }
}

fn validate(file: ModelFile) -> Result<Igmn> {
    let cfg = file
        .config
        .check()
        .map_err(|e| corrupt(format!("invalid configuration: {e}")))?;
    let d = cfg.dim();
    let mut ids = std::collections::BTreeSet::new();
    for (j, c) in file.components.iter().enumerate() {
        let bad = |what: &str| corrupt(format!("component {j}: {what}"));
        if !ids.insert(c.id) || c.id >= file.next_id {
            return Err(bad("duplicate or out-of-range id"));
        }
        if c.mean.len() != d || c.mat.len() != d * d {
            return Err(bad("wrong dimension"));
        }
        if c.mean.iter().chain(&c.mat).any(|v| !v.is_finite()) || !c.log_det.is_finite() {
            return Err(bad("non-finite value"));
        }
        if !(c.sp >= 1.0 && c.sp.is_finite()) || c.age == 0 {
            return Err(bad("sp must be at least 1, age at least 1"));
        }
        if c.born > file.stats.learned {
            return Err(bad("created after the last learned vector"));
        }
        if !(c.cond >= 1.0 && c.cond.is_finite()) {
            return Err(bad("condition estimate must be finite and at least 1"));
        }
        if c.since_refresh > file.config.refresh_every {
            return Err(bad("refresh counter beyond its period"));
        }
        if !linalg::is_spd(&c.mat, d) {
            return Err(bad("matrix is not symmetric positive definite"));
        }
        let mut l = c.mat.clone();
        linalg::cholesky_in_place(&mut l, d);
        let fresh = match file.config.engine {
            crate::config::Engine::Fast => -linalg::chol_logdet(&l, d),
            crate::config::Engine::Naive => linalg::chol_logdet(&l, d),
        };
        if (fresh - c.log_det).abs() > 1e-6 * fresh.abs().max(1.0) {
            return Err(bad("log-determinant does not match the matrix"));
        }
    }
    let mut net = Igmn::from_parts(cfg, file.components, file.next_id, file.stats);
    net.notes = file.notes;
    Ok(net)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Region;

    /// The network's file re-encoded in an older format (`version` 2 or 3).
    fn old_file(bytes: &[u8], version: u32, floor: f64) -> Vec<u8> {
        let payload = &bytes[20..bytes.len() - 8];
        let (f, _): (ModelFile, usize) =
            bincode::serde::decode_from_slice(payload, bincode::config::standard()).unwrap();
        let c = f.config;
        let config = ConfigV3 {
            regions: c
                .regions
                .into_iter()
                .map(|r| RegionV3 {
                    name: r.name,
                    min: r.min,
                    max: r.max,
                    labels: r.labels,
                })
                .collect(),
            delta: c.delta,
            novelty: c.novelty,
            reconstruction: c.reconstruction,
            posterior: c.posterior,
            removal: c.removal,
            v_min: c.v_min,
            sp_min: c.sp_min,
            update_form: c.update_form,
            after_create: c.after_create,
            pd_loss: c.pd_loss,
            raw_densities: c.raw_densities,
            engine: c.engine,
            kernel: c.kernel,
            parallelism: c.parallelism,
            refresh_every: c.refresh_every,
        };
        let std = bincode::config::standard();
        let p = if version == FORMAT_V2 {
            let old = ModelFileV2 {
                config,
                components: f.components,
                next_id: f.next_id,
                stats: f.stats,
            };
            bincode::serde::encode_to_vec(&old, std).unwrap()
        } else {
            let old = ModelFileV3 {
                config,
                variance_floor: floor,
                components: f.components,
                next_id: f.next_id,
                stats: f.stats,
            };
            bincode::serde::encode_to_vec(&old, std).unwrap()
        };
        framed(version, &p)
    }

    /// A configuration as formats 4 and 5 store it (it must have no per-dimension δ).
    fn v5_config(c: IgmnConfig) -> ConfigV5 {
        config_with_regions!(
            ConfigV5,
            c,
            c.regions
                .into_iter()
                .map(|r| {
                    assert!(r.deltas.is_empty());
                    RegionV5 {
                        name: r.name,
                        min: r.min,
                        max: r.max,
                        labels: r.labels,
                        delta: r.delta,
                    }
                })
                .collect()
        )
    }

    /// `payload` framed as a file of format `version`.
    fn framed(version: u32, p: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&version.to_le_bytes());
        out.extend_from_slice(&(p.len() as u64).to_le_bytes());
        out.extend_from_slice(p);
        out.extend_from_slice(&fnv1a(p).to_le_bytes());
        out
    }

    #[test]
    fn version_5_files_load_and_per_dimension_deltas_round_trip() {
        let regions = vec![
            Region::uniform("x", 2, 0.0, 1.0).with_delta(0.2),
            Region::uniform("y", 1, 0.0, 1.0),
        ];
        let mut net = Igmn::new(IgmnConfig::new(regions.clone())).unwrap();
        for t in 0..50 {
            let x = t as f64 / 50.0;
            net.learn(&[x, (x * 7.0).sin().abs(), x * x]).unwrap();
        }
        net.set_note("igmn.ignore", "id");
        let plain = net.to_bytes().unwrap();
        let payload = &plain[20..plain.len() - 8];
        let (f, _): (ModelFile, usize) =
            bincode::serde::decode_from_slice(payload, bincode::config::standard()).unwrap();
        let v5 = ModelFileV5 {
            config: v5_config(f.config),
            components: f.components,
            next_id: f.next_id,
            stats: f.stats,
            notes: f.notes,
        };
        let p = bincode::serde::encode_to_vec(&v5, bincode::config::standard()).unwrap();
        let back = Igmn::from_bytes(&framed(FORMAT_V5, &p)).unwrap();
        assert_eq!(back.to_bytes().unwrap(), plain);
        assert_eq!(back.config().raw().regions, regions);
        // A per-dimension δ survives save and load.
        let mut fine = regions;
        fine[0].deltas = vec![0.2, 0.05];
        let mut net = Igmn::new(IgmnConfig::new(fine.clone())).unwrap();
        net.learn(&[0.5, 0.5, 0.5]).unwrap();
        let back = Igmn::from_bytes(&net.to_bytes().unwrap()).unwrap();
        assert_eq!(back.config().raw().regions, fine);
        assert_eq!(back, net);
    }

    #[test]
    fn version_4_files_load_without_notes_and_notes_round_trip() {
        let mut net = Igmn::new(IgmnConfig::new(vec![Region::uniform("x", 2, 0.0, 1.0)])).unwrap();
        for t in 0..50 {
            let x = t as f64 / 50.0;
            net.learn(&[x, (x * 7.0).sin().abs()]).unwrap();
        }
        let plain = net.to_bytes().unwrap();
        let payload = &plain[20..plain.len() - 8];
        let (f, _): (ModelFile, usize) =
            bincode::serde::decode_from_slice(payload, bincode::config::standard()).unwrap();
        let v4 = ModelFileV4 {
            config: v5_config(f.config),
            components: f.components,
            next_id: f.next_id,
            stats: f.stats,
        };
        let p = bincode::serde::encode_to_vec(&v4, bincode::config::standard()).unwrap();
        let back = Igmn::from_bytes(&framed(FORMAT_V4, &p)).unwrap();
        assert!(back.notes().is_empty());
        assert_eq!(back.to_bytes().unwrap(), plain);
        net.set_note("igmn.ignore", "label,id");
        let back = Igmn::from_bytes(&net.to_bytes().unwrap()).unwrap();
        assert_eq!(back.note("igmn.ignore"), Some("label,id"));
        assert_eq!(back, net);
    }

    #[test]
    fn version_2_and_3_files_load_with_the_new_options_off() {
        for floor in [0.0, 0.5] {
            let cfg =
                IgmnConfig::classic(vec![Region::uniform("x", 2, 0.0, 1.0)]).variance_floor(floor);
            let mut net = Igmn::new(cfg).unwrap();
            for t in 0..50 {
                let x = t as f64 / 50.0;
                net.learn(&[x, (x * 7.0).sin().abs()]).unwrap();
            }
            let bytes = net.to_bytes().unwrap();
            if floor == 0.0 {
                let back = Igmn::from_bytes(&old_file(&bytes, FORMAT_V2, 0.0)).unwrap();
                assert_eq!(back.to_bytes().unwrap(), bytes);
            }
            let back = Igmn::from_bytes(&old_file(&bytes, FORMAT_V3, floor)).unwrap();
            assert_eq!(back.to_bytes().unwrap(), bytes);
            assert_eq!(back.config().raw().variance_floor, floor);
        }
    }
}
