//! The lean layout: the thesis pair (`lean1`: `B.x B.y M.xx M.yy`, `lean2`: `M.xy`, at
//! every level), written band by band as the chain comes out of the pass ([`plan`]).

use std::time::Instant;

use lean_core::layout::Layout;
use lean_core::names::Named;
use lean_core::normal::YConvention;
use lean_core::storage::{PackOptions, TextureFormat};
use lean_core::{Error, Param};
use lean_format::bake_id::BakeId;
use lean_format::digest::FileDigest;
use lean_format::sidecar::{Counts, Sidecar, TextureRecord};
use lean_format::{Container, Stamp};

use super::{LayoutBake, Started, commit_and_report, layout_sidecar, refuse_base};
use crate::atomic::Staged;
use crate::commit::{self, file_name};
use crate::options::BakeOptions;
use crate::prepare::{input_hash, prepare_bytes};
use crate::report::{BakeFailure, BakeReport};
use plan::{KtxHeader, Plan};

mod plan;

pub(crate) struct Lean;

impl LayoutBake for Lean {
    fn layout(&self) -> Layout {
        Layout::Lean
    }

    fn check(&self, opts: &BakeOptions) -> Result<(), Error> {
        refuse_base(opts)?;
        if opts.format == TextureFormat::Bc {
            return Err(Error::invalid(
                Param::Format,
                "bc applies to the roughness and clean layouts only: the pair's M - B^2 cancels in block compression (docs/FORMATS.md, Block compression)",
            ));
        }
        Ok(())
    }

    fn stamp_fields(&self, opts: &BakeOptions) -> Vec<(&'static str, String)> {
        base_variance_stamp(opts)
    }

    fn record_fields(&self, _: &BakeOptions, _: Option<&str>, _: &mut serde_json::Value) {
        // None: the pair's bake ids are those of bakes before layouts.
    }

    fn bake(&self, job: Started<'_>) -> Result<BakeReport, BakeFailure> {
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
        let (lean1, lean2) = out.two();
        let [c1, c2] = containers[..] else {
            unreachable!("checked: one container per texture")
        };

        let base_variance = opts.base_power.map(|s| 1.0 / s);
        let pack = PackOptions {
            scale: opts.scale,
            base_variance: base_variance.unwrap_or(0.0),
        };
        let mut staged = Staged::new();
        // An uncompressed KTX2 pair's headers are sized before the pass: the bake id needs the
        // input's hash first (which the pass then does not compute again).
        let early_ktx2 = (c1, c2) == (Container::Ktx2, Container::Ktx2)
            && opts.zstd.is_none()
            && opts.from_height.is_none();
        let hash = dims.filter(|_| early_ktx2).map(|d| (d, input_hash(&bytes)));
        let header = hash.as_ref().map(|(d, h)| KtxHeader {
            size: (d.width, d.height),
            id: opts.bake_id(h, None),
        });
        let plan = Plan::choose(input, out, (c1, c2), opts, &pack, &mut staged, header)?;
        let known = hash.map(|(_, h)| h);
        let prepared = prepare_bytes(input, &bytes, known, opts, &mut timings, plan.sink())?;
        drop(bytes);
        let id = opts.bake_id(&prepared.bytes_hash, None);

        let packer = opts
            .storage_format()
            .packer(&prepared.chain, &pack)
            .map_err(|e| e.with_path(input))?;
        let chain = packer.chain();
        let stamps = pair_stamps(opts, &id, packer.scale());
        let stats = plan.write(&packer, &stamps, &mut staged, &mut timings)?;

        let t = Instant::now();
        let [d1, d2]: [FileDigest; 2] = commit::staged_digests(&staged, out)?
            .try_into()
            .expect("a digest per texture");
        let (width, height) = chain.level_dims(0);
        let levels = chain.level_count() as u32;
        let counts = Counts::new(&prepared.stats, stats.psd_fixes);
        let texel = opts.storage_format().name();
        let record = |role: &str, path: &std::path::Path, digest| TextureRecord {
            role: role.into(),
            file: file_name(path),
            texel: texel.into(),
            digest,
        };
        let sidecar = Sidecar {
            format: opts.storage_format().into(),
            // The chain's frame is Y-up whatever the input's convention.
            normal_y_convention: YConvention::YUp,
            scale: Some(packer.scale()),
            base_variance_baked: base_variance,
            base_power_baked: opts.base_power,
            max_supported_power: Some(stats.max_power()),
            max_covariance_error: Some(stats.max_cov_error),
            textures: vec![record("lean1", lean1, d1), record("lean2", lean2, d2)],
            ..layout_sidecar(
                Layout::Lean,
                opts,
                (input, &prepared.bytes_hash),
                (width, height, levels),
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
}

/// The pair's stamps: the bake id and the key values, the packing scale among them.
fn pair_stamps(opts: &BakeOptions, id: &BakeId, scale: f32) -> Vec<Stamp> {
    opts.stamps(id, &[("scale", scale.to_string())])
}

/// The base variance baked in (`--base-power S`: `1/S`), as the lean and clean layouts stamp it.
pub(super) fn base_variance_stamp(opts: &BakeOptions) -> Vec<(&'static str, String)> {
    opts.base_power
        .map(|s| ("baseVarianceBaked", (1.0 / s).to_string()))
        .into_iter()
        .collect()
}
