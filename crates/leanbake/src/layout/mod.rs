//! The layouts a bake can write, as peers behind one interface ([`LayoutBake`]): each
//! layout's module holds what only it knows (the options it takes, its textures' roles, its
//! stamps and bake-id fields, its memory beyond the shared chain, and its bake), and the
//! pipeline around them ([`crate::bake`], [`crate::prepare`], [`crate::commit`]) is written
//! once. Adding a layout is one module here and one arm in [`of`].

use std::path::Path;
use std::time::Instant;

use lean_core::layout::Layout;
use lean_core::names::Named;
use lean_core::{Error, input};
use lean_format::Container;
use lean_format::bake_id::BakeId;
use lean_format::sidecar::{Counts, InputInfo, SIDECAR_VERSION, Sidecar};

use crate::commit;
use crate::options::{BakeOptions, generator};
use crate::outputs::Outputs;
use crate::prepare::input_hash;
use crate::report::{BakeFailure, BakeReport, ms};

mod clean;
mod lean;
mod roughness;

/// What one layout knows, and nothing the others share.
pub(crate) trait LayoutBake: Sync {
    /// Refuse the options this layout does not take (the caller's mistakes: exit 2).
    fn check(&self, opts: &BakeOptions) -> Result<(), Error>;

    /// Its textures' roles with these options, in the order they are given
    /// ([`Layout::role_sets`]).
    fn roles(&self, opts: &BakeOptions) -> &'static [&'static str] {
        let _ = opts;
        self.layout().roles()
    }

    /// Which layout this is.
    fn layout(&self) -> Layout;

    /// Its stamp entries beside the common ones (`leanbake.<key>` in KTX2 files).
    fn stamp_fields(&self, opts: &BakeOptions) -> Vec<(&'static str, String)>;

    /// Its fields in the bake id's record of output options (`roughness_sha256`: the base
    /// map's hash where the base comes from one): by default the layout and where the base
    /// roughness came from ([`layout_record`]).
    fn record_fields(
        &self,
        opts: &BakeOptions,
        roughness_sha256: Option<&str>,
        record: &mut serde_json::Value,
    ) {
        layout_record(opts, roughness_sha256, record);
    }

    /// The memory its bake needs beyond the shared chain's estimate, for a map of `dims`
    /// whose filtered moments take `moment` bytes a texel ([`crate::estimate`]), written to
    /// `containers`; by default none.
    fn peak_beyond_chain(
        &self,
        opts: &BakeOptions,
        dims: lean_core::input::Dimensions,
        moment: u64,
        containers: &[lean_format::Container],
    ) -> u64 {
        let _ = (opts, dims, moment, containers);
        0
    }

    /// Bake `job`: prepare the input, encode and stage the textures, then hand the sidecar to
    /// [`commit_and_report`].
    fn bake(&self, job: Started<'_>) -> Result<BakeReport, BakeFailure>;
}

/// Every layout's last step: seal `sidecar`, stage it beside `staged`'s textures and commit
/// them all ([`commit::finish`]), then report the bake as the sidecar records it.
pub(crate) fn commit_and_report(
    (staged, out): (crate::atomic::Staged, &Outputs),
    sidecar: Sidecar,
    (input, findings): (&Path, Vec<lean_core::validate::Finding>),
    mut timings: crate::report::Timings,
    clocks: (Instant, Instant),
) -> Result<BakeReport, BakeFailure> {
    let sidecar = sidecar.sealed();
    commit::finish(staged, out, &sidecar, &mut timings, clocks)?;
    Ok(BakeReport::of_sidecar(
        input, out, &sidecar, findings, timings,
    ))
}

/// The layout's rules and bake.
pub(crate) fn of(layout: Layout) -> &'static dyn LayoutBake {
    match layout {
        Layout::Lean => &lean::Lean,
        Layout::Clean => &clean::Clean,
        Layout::Roughness => &roughness::Roughness,
    }
}

/// A bake past its checks and its lock, its input read: what each layout's bake starts from.
pub(crate) struct Started<'a> {
    pub input: &'a Path,
    pub out: &'a Outputs,
    pub opts: &'a BakeOptions,
    /// One per output, in role order.
    pub containers: Vec<Container>,
    /// The input's dimensions, where its header could be read.
    pub dims: Option<input::Dimensions>,
    pub bytes: Vec<u8>,
    pub timings: crate::report::Timings,
    pub start: Instant,
}

impl Started<'_> {
    /// With `--skip-unchanged`, the report of a bake skipped because outputs with this
    /// bake's id are there and verify (`roughness_sha256`: the base map's hash, part of the
    /// id where the base is a file).
    pub fn skipped(&self, roughness_sha256: Option<&str>) -> Option<BakeReport> {
        if !self.opts.skip_unchanged {
            return None;
        }
        let id = self
            .opts
            .bake_id(&input_hash(&self.bytes), roughness_sha256);
        let side = commit::up_to_date(self.out, &id)?;
        Some(BakeReport::skipped(
            self.input,
            self.out,
            &side,
            ms(self.start),
        ))
    }
}

/// Refuse a base roughness: only the roughness layout takes one.
fn refuse_base(opts: &BakeOptions) -> Result<(), Error> {
    match &opts.roughness {
        Some(base) => Err(Error::invalid(
            base.param(),
            "applies to the roughness layout only",
        )),
        None => Ok(()),
    }
}

/// The bake-id fields of every layout but the pair's (whose record has none: its ids are
/// those of bakes before layouts): the layout and where the base roughness came from.
fn layout_record(
    opts: &BakeOptions,
    roughness_sha256: Option<&str>,
    record: &mut serde_json::Value,
) {
    use crate::options::RoughnessBase;
    record["layout"] = opts.layout.name().into();
    let (constant, orm) = match &opts.roughness {
        Some(RoughnessBase::Constant(r)) => (Some(*r), false),
        Some(RoughnessBase::Orm(_)) => (None, true),
        _ => (None, false),
    };
    record["base_roughness"] = constant.into();
    record["orm"] = orm.into();
    record["roughness_map_sha256"] = roughness_sha256.into();
}

/// What every layout's sidecar says (the layout, format, decode, size, input, counts and
/// id); no textures and no layout-specific figures yet (the callers add theirs).
fn layout_sidecar(
    layout: Layout,
    opts: &BakeOptions,
    (input, bytes_hash): (&Path, &str),
    (width, height, levels): (u32, u32, u32),
    counts: Counts,
    bake_id: &BakeId,
) -> Sidecar {
    Sidecar {
        sidecar_version: SIDECAR_VERSION,
        layout_version: lean_core::LAYOUT_VERSION,
        generator: generator(),
        layout,
        format: opts.format,
        input_y_convention: opts.decode.y,
        normal_y_convention: opts.decode.y,
        wrap: opts.edge,
        z_min: opts.decode.z_min,
        width,
        height,
        levels,
        scale: None,
        base_power_baked: None,
        base_roughness: None,
        roughness_input: None,
        max_roughness_error: None,
        base_variance_baked: None,
        max_supported_power: None,
        max_covariance_error: None,
        slope_offset: None,
        moment_offset: None,
        textures: Vec::new(),
        input: InputInfo {
            file: commit::file_name(input),
            sha256: bytes_hash.to_string(),
        },
        counts,
        bake_id: bake_id.to_hex(),
        seal: None,
    }
}
