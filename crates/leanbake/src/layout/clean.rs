//! The CLEAN layout's bake (`--layout clean`): one texture, `(B.x, B.y, m, 1)` at every
//! level, half the bytes of the pair at the price of the covariance's anisotropy
//! (`lean_core::clean`). The chain is the pair's (same decode, checks and filtering); the
//! texture is written band by band as it is made.

use std::time::Instant;

use lean_core::clean::{CleanBands, CleanLevelOne};
use lean_core::layout::Layout;
use lean_core::names::Named;
use lean_core::normal::YConvention;
use lean_core::pass::PassSink;
use lean_core::storage::TextureFormat;
use lean_core::storage::block::Bc6hQuality;
use lean_core::{Error, Param};
use lean_format::sidecar::{Counts, Sidecar, TextureRecord};
use lean_format::spill::Spill;
use lean_format::stream::{self, Target};

use super::lean::base_variance_stamp;
use super::{LayoutBake, Started, commit_and_report, layout_record, layout_sidecar, refuse_base};
use crate::atomic::Staged;
use crate::commit::{self, file_name};
use crate::options::BakeOptions;
use crate::prepare::prepare_bytes;
use crate::report::{BakeFailure, BakeReport, ms};

pub(crate) struct Clean;

impl LayoutBake for Clean {
    fn layout(&self) -> Layout {
        Layout::Clean
    }

    fn check(&self, opts: &BakeOptions) -> Result<(), Error> {
        refuse_base(opts)?;
        if opts.scale.is_some() {
            return Err(Error::invalid(
                Param::Scale,
                "applies to the lean layout's unorm formats only: the clean texture is half or float",
            ));
        }
        lean_core::clean::check_format(opts.format).map(|_| ())
    }

    fn stamp_fields(&self, opts: &BakeOptions) -> Vec<(&'static str, String)> {
        base_variance_stamp(opts)
    }

    fn record_fields(
        &self,
        opts: &BakeOptions,
        roughness_sha256: Option<&str>,
        record: &mut serde_json::Value,
    ) {
        layout_record(opts, roughness_sha256, record);
        // Basic is left out: its blocks are those of bakes before the option, and so are
        // their ids; any other search makes other blocks.
        let quality = opts.bc6h_quality.unwrap_or_default();
        if opts.format == TextureFormat::Bc && quality != Bc6hQuality::Basic {
            record["bc6h_quality"] = quality.name().into();
        }
    }

    /// One band in flight (level 1 waits in a scratch file); the texture itself is written as
    /// it is made.
    fn peak_beyond_chain(
        &self,
        opts: &BakeOptions,
        dims: lean_core::input::Dimensions,
        _moment: u64,
        _containers: &[lean_format::Container],
    ) -> u64 {
        let texels = dims.width as u64 * dims.height as u64;
        let texel = match opts.format {
            TextureFormat::Plain(f) => f.bytes_per_texel() as u64,
            TextureFormat::Bc => 1,
        };
        2 * texels.min(64 * dims.width as u64) * texel
    }

    fn bake(&self, job: Started<'_>) -> Result<BakeReport, BakeFailure> {
        bake(job)
    }
}

/// Bake `job` in the clean layout.
fn bake(job: Started<'_>) -> Result<BakeReport, BakeFailure> {
    if let Some(report) = job.skipped(None) {
        return Ok(report);
    }
    let Started {
        input,
        out,
        opts,
        containers,
        bytes,
        dims,
        mut timings,
        start,
        ..
    } = job;
    // Level 1 is taken from the pass as it filters it (where the pass can hand it over), so
    // the chain need not keep it, and waits in a scratch file beside the output until its
    // turn: packed in half or float; in BC6H, whose offsets need every level before the
    // first block, the four moments it reads.
    let base_variance = opts.base_power.map(|s| 1.0 / s);
    let (path, role) = (out.first(), opts.roles()[0]);
    let spill = match dims {
        Some(_) => {
            Some(Spill::create_in(crate::atomic::folder_of(path)).map_err(|e| e.with_path(input))?)
        }
        None => None,
    };
    let level_one = dims.zip(spill.as_ref()).and_then(|(d, spill)| {
        CleanLevelOne::new(
            (d.width, d.height),
            opts.format,
            base_variance.unwrap_or(0.0),
            spill,
        )
    });
    let sink = level_one.as_ref().map(|s| s as &dyn PassSink);
    let prepared = prepare_bytes(input, &bytes, None, opts, &mut timings, sink)?;
    drop(bytes);
    let id = opts.bake_id(&prepared.bytes_hash, None);

    let t = Instant::now();
    let handed = level_one
        .map(CleanLevelOne::finish)
        .transpose()
        .map_err(|e| e.with_path(input))?
        .flatten()
        .filter(|_| prepared.chain.first_stored() == 2);
    let bands = CleanBands::new(
        &prepared.chain,
        opts.format,
        base_variance.unwrap_or(0.0),
        handed,
    )
    .map_err(|e| e.with_path(input))?
    .bc6h_quality(opts.bc6h_quality.unwrap_or_default());
    let shape = bands.shape();
    // Only the blocks are offset; the float formats store the moments as they are.
    let offsets = shape.block.map(|_| bands.offsets());
    let measured: Vec<(&'static str, String)> = offsets
        .iter()
        .flat_map(|(c, d)| {
            [
                ("slopeOffset", c.to_string()),
                ("momentOffset", d.to_string()),
            ]
        })
        .collect();
    let stamps = opts.stamps(&id, &measured);
    let container = containers[0];
    let mut staged = Staged::new();
    // Written band by band as it is made: the texture is never held whole.
    let stats = staged.stage(path, |w| {
        let target = Target {
            container,
            shape: &shape,
            name: role,
            stamp: &stamps[0],
            path,
            w,
        };
        stream::write_one(target, |sink| {
            bands
                .encode(container.level_order(), |k, bytes| sink.put(k, bytes))
                .map_err(|e| e.with_path(input))
        })
    })?;
    drop(prepared.chain);
    timings.pack_ms += ms(t);
    let t = Instant::now();
    let digest = commit::staged_digests(&staged, out)?.remove(0);
    let (width, height) = shape.sizes[0];
    let count = shape.sizes.len() as u32;
    let counts = Counts::new(&prepared.stats, stats.psd_fixes);
    let sidecar = Sidecar {
        // B is a slope in the chain's Y-up frame, as in the pair.
        normal_y_convention: YConvention::YUp,
        base_variance_baked: base_variance,
        max_supported_power: Some(stats.max_power()),
        max_covariance_error: Some(stats.max_cov_error),
        slope_offset: offsets.map(|o| o.0),
        moment_offset: offsets.map(|o| o.1),
        textures: vec![TextureRecord {
            role: role.into(),
            file: file_name(path),
            texel: shape.type_name().into(),
            digest,
        }],
        ..layout_sidecar(
            Layout::Clean,
            opts,
            (input, &prepared.bytes_hash),
            (width, height, count),
            counts,
            &id,
        )
    };
    commit_and_report(
        (staged, out),
        sidecar,
        (input, prepared.findings),
        timings,
        (t, start),
    )
}
