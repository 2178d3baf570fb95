//! The roughness layout's bake (`--layout roughness`): a normal texture and a perceptual
//! roughness texture whose every MIP level carries the variance of the normals it averages
//! (SPEC section 8), for engines that shade a metallic-roughness material. The chain is the
//! pair's (same decode, checks and filtering); what differs is the export: both textures are
//! encoded band by band and written as they are made.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::time::Instant;

use lean_core::Error;
use lean_core::input;
use lean_core::layout::Layout;
use lean_core::pass::PassSink;
use lean_core::roughness::{self, BaseRoughness, LevelOneEncoder, OrmLevels, RoughnessMap};
use lean_format::Container;
use lean_format::digest::FileDigest;
use lean_format::placed::{Placed, PlacedLevelOne};
use lean_format::sidecar::{Counts, InputInfo, Sidecar, TextureRecord};
use lean_format::stream::{self, Target};

use lean_core::Param;
use lean_core::names::Named;

use super::{LayoutBake, Started, commit_and_report, layout_sidecar};
use crate::atomic::Staged;
use crate::commit::{self, file_name};
use crate::options::{BakeOptions, RoughnessBase};
use crate::prepare::{input_hash, prepare_bytes};
use crate::report::{BakeFailure, BakeReport, ms};

pub(crate) struct Roughness;

impl LayoutBake for Roughness {
    fn layout(&self) -> Layout {
        Layout::Roughness
    }

    fn check(&self, opts: &BakeOptions) -> Result<(), Error> {
        let Some(base) = &opts.roughness else {
            return Err(Error::invalid(
                Param::Layout,
                "roughness needs the base roughness: a constant, a roughness map or an ORM texture",
            ));
        };
        if let RoughnessBase::Constant(r) = base
            && !(0.0..=1.0).contains(r)
        {
            return Err(Error::invalid(
                Param::BaseRoughness,
                format!("{r} is not a roughness between 0 and 1"),
            ));
        }
        let lean_only = |param, why: &str| {
            Error::invalid(param, format!("applies to the lean layout only: {why}"))
        };
        if opts.base_power.is_some() {
            return Err(lean_only(
                Param::BasePower,
                "the roughness layout's base is the base roughness",
            ));
        }
        if opts.scale.is_some() {
            return Err(lean_only(
                Param::Scale,
                "the roughness layout stores normals as 0.5 n + 0.5",
            ));
        }
        Ok(())
    }

    /// `normal` and `roughness`, or `normal` and `orm` where the base is an ORM texture.
    fn roles(&self, opts: &BakeOptions) -> &'static [&'static str] {
        let sets = Layout::Roughness.role_sets();
        match opts.roughness {
            Some(RoughnessBase::Orm(_)) => sets[1],
            _ => sets[0],
        }
    }

    fn stamp_fields(&self, opts: &BakeOptions) -> Vec<(&'static str, String)> {
        let mut fields = vec![("normalYConvention", opts.decode.y.name().to_string())];
        if let Some(RoughnessBase::Constant(r)) = opts.roughness {
            fields.push(("baseRoughness", r.to_string()));
        }
        fields
    }

    /// One band of the export's normals and roughness at a time (64 rows of 16 bytes a
    /// texel, and BC's inputs beside them; level 1 goes to the files or to a scratch file as
    /// the pass makes it), or both textures encoded whole where the two files hold their
    /// levels in different orders (eight channels at most, or 2 bytes a texel in BC, every
    /// level); a roughness map's fourth powers (f64, level 0's and the coarser levels') with
    /// its decoded samples (at most 4 float channels); an ORM texture's occlusion and
    /// metallic, every level in f32, filtered from f64 level 0.
    fn peak_beyond_chain(
        &self,
        opts: &BakeOptions,
        dims: lean_core::input::Dimensions,
        _moment: u64,
        containers: &[Container],
    ) -> u64 {
        let texels = dims.width as u64 * dims.height as u64;
        let export = texels.min(64 * dims.width as u64) * (16 + 16);
        let per_texel = match opts.format {
            // BC5 and BC4 or BC7: at most 2 bytes a texel.
            lean_core::storage::TextureFormat::Bc => 2,
            lean_core::storage::TextureFormat::Plain(f) => 8 * f.channel_bytes() as u64,
        };
        let streamed = matches!(containers, [a, b] if a.level_order() == b.level_order());
        // Level 1 goes to the files or to a scratch file during the pass where both files
        // hold their levels in one order.
        let encoded = if streamed {
            0
        } else {
            texels * 4 / 3 * per_texel
        };
        let map = match &opts.roughness {
            Some(RoughnessBase::Map(_)) => texels * (8 + 16) + texels / 3 * 8,
            Some(RoughnessBase::Orm(_)) => {
                texels * (8 + 16) + texels / 3 * 8 + texels * 4 / 3 * 8 + texels * 8
            }
            _ => 0,
        };
        export + encoded + map
    }

    fn bake(&self, job: Started<'_>) -> Result<BakeReport, BakeFailure> {
        bake(job)
    }
}

/// The file the base roughness comes from, read and hashed (its hash is part of the bake id)
/// and checked to be the normal map's size from the headers; decoded by [`decode_base`] only
/// where the bake is not skipped.
struct BaseFile<'a> {
    path: &'a Path,
    bytes: Vec<u8>,
    info: InputInfo,
}

fn read_base<'a>(job: &Started<'a>) -> Result<Option<BaseFile<'a>>, Error> {
    let base = job
        .opts
        .roughness
        .as_ref()
        .expect("checked: the layout has a base");
    let Some(path) = base.file() else {
        return Ok(None);
    };
    let bytes = input::read_input(path)?;
    let dims = input::dimensions(&bytes, path).map_err(|e| e.with_path(path))?;
    if let Some(n) = job
        .dims
        .filter(|n| (n.width, n.height) != (dims.width, dims.height))
    {
        // The files disagree, not the options: an input error (exit 1), naming the map.
        return Err(Error::input(
            "size-mismatch",
            format!(
                "the map is {}x{} and the normal map {}x{}: they must be the same size",
                dims.width, dims.height, n.width, n.height
            ),
        )
        .with_path(path));
    }
    let info = InputInfo {
        file: file_name(path),
        sha256: input_hash(&bytes),
    };
    Ok(Some(BaseFile { path, bytes, info }))
}

/// The base roughness the options name, and an ORM texture's other channels.
fn decode_base(
    base: &RoughnessBase,
    file: Option<&BaseFile<'_>>,
) -> Result<(BaseRoughness, Option<OrmLevels>), Error> {
    let f = match (base, file) {
        (RoughnessBase::Constant(r), _) => return Ok((BaseRoughness::Constant(*r), None)),
        (_, Some(f)) => f,
        (_, None) => unreachable!("read_base reads a map's file"),
    };
    let image = input::decode(&f.bytes, f.path).map_err(|e| e.with_path(f.path))?;
    let orm = match base {
        RoughnessBase::Orm(_) => {
            Some(OrmLevels::from_image(&image).map_err(|e| e.with_path(f.path))?)
        }
        _ => None,
    };
    let map = RoughnessMap::from_image(&image).map_err(|e| e.with_path(f.path))?;
    Ok((BaseRoughness::Map(map), orm))
}

/// Bake `job` in the roughness layout.
fn bake(job: Started<'_>) -> Result<BakeReport, BakeFailure> {
    let file = read_base(&job)?;
    if let Some(report) = job.skipped(file.as_ref().map(|f| f.info.sha256.as_str())) {
        return Ok(report);
    }
    let base_option = job.opts.roughness.as_ref().expect("checked: a base");
    let (base, orm) = decode_base(base_option, file.as_ref())?;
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
    // The map's bytes go; its record stays for the sidecar.
    let map_info = file.map(|f| f.info);
    let map_sha = map_info.as_ref().map(|m| m.sha256.as_str());
    let [c1, c2] = containers[..] else {
        unreachable!("checked: one container per texture")
    };
    let (first, second) = out.two();
    let mut staged = Staged::new();
    // Level 1 is encoded as the pass filters it (where the pass can hand it over), so the
    // chain need not keep it; every other level is exported from the chain. In a DDS pair
    // it goes straight to its place in both files, which are created before the pass; in
    // other pairs written band by band, to a scratch file until its turn.
    let streamed = c1.level_order() == c2.level_order();
    let placer = match dims {
        Some(d) if streamed => {
            let [s1, s2] = roughness::shapes(opts.format, orm.is_some(), (d.width, d.height));
            let placer = if (c1, c2) == (Container::Dds, Container::Dds) {
                let files = [
                    (first, staged.create_file(first)?),
                    (second, staged.create_file(second)?),
                ];
                PlacedLevelOne::dds([&s1, &s2], files)
            } else {
                PlacedLevelOne::spill([&s1, &s2], crate::atomic::folder_of(first))
            };
            Some(placer.map_err(|e| e.with_path(input))?)
        }
        _ => None,
    };
    let level_one = dims.map(|d| {
        let encoder = LevelOneEncoder::new(
            (d.width, d.height),
            &base,
            opts.format,
            opts.decode.y,
            orm.as_ref(),
        );
        match &placer {
            Some(p) => encoder.placing(p),
            None => encoder,
        }
    });
    let sink = level_one.as_ref().map(|e| e as &dyn PassSink);
    let prepared = prepare_bytes(input, &bytes, None, opts, &mut timings, sink)?;
    drop(bytes);
    let id = opts.bake_id(&prepared.bytes_hash, map_sha);

    let t = Instant::now();
    let level_one = level_one
        .and_then(LevelOneEncoder::finish)
        .filter(|_| prepared.chain.first_stored() == 2);
    let (files, spilled) = match placer.map(PlacedLevelOne::finish).transpose()? {
        Some(Placed::Files(files)) => (Some(files), None),
        Some(Placed::Spilled(level)) => (None, Some(level)),
        None => (None, None),
    };
    let bands = roughness::Bands {
        chain: &prepared.chain,
        base: &base,
        format: opts.format,
        y: opts.decode.y,
        orm: orm.as_ref(),
    };
    // The export's refusals are of the base (a map of another size); encoding's of the input.
    let named = |e: Error| match (e.code(), opts.roughness.as_ref().and_then(|b| b.file())) {
        ("size-mismatch", Some(map)) => e.with_path(map),
        _ => e.with_path(input),
    };
    let [first_role, second_role] = opts.roles() else {
        unreachable!("the roughness layout has two textures")
    };
    let stamps = opts.stamps(&id, &[]);
    let shapes = roughness::shapes(opts.format, orm.is_some(), prepared.chain.level_dims(0));
    // Both textures go to their files band by band as they are made, where both files hold
    // their levels in one order (a DDS and a KTX2 do not: then both are made whole first).
    let max_error = if streamed {
        let write = |w1: &mut BufWriter<File>, w2: &mut BufWriter<File>| {
            stream::write_two(
                Target {
                    container: c1,
                    shape: &shapes[0],
                    name: first_role,
                    stamp: &stamps[0],
                    path: first,
                    w: w1,
                },
                Target {
                    container: c2,
                    shape: &shapes[1],
                    name: second_role,
                    stamp: &stamps[1],
                    path: second,
                    w: w2,
                },
                |s1, s2| {
                    bands
                        .encode(level_one, c1.level_order(), |k, band| match band {
                            Some((n, r)) => {
                                let (a, b) = rayon::join(|| s1.put(k, n), || s2.put(k, r));
                                a.and(b)
                            }
                            // Placed by the pass: in a scratch file, replayed now; in
                            // both files, passed over.
                            None => match &spilled {
                                Some(level) => level
                                    .replay(0, |b| s1.put(k, b))
                                    .and_then(|()| level.replay(1, |b| s2.put(k, b))),
                                None => s1.skip(k).and_then(|()| s2.skip(k)),
                            },
                        })
                        .map_err(named)
                },
            )
        };
        match files {
            Some(files) => Staged::fill_pair((first, second), files, write)?,
            None => staged.stage_pair(first, second, write)?,
        }
    } else {
        let textures = bands.textures(level_one).map_err(named)?;
        let (normal, rough) = (&textures.normal, &textures.roughness);
        staged.stage_parallel(
            (first, |w| c1.write_plain(normal, first_role, &stamps[0], w)),
            (second, |w| {
                c2.write_plain(rough, second_role, &stamps[1], w)
            }),
        )?;
        textures.max_error
    };
    timings.pack_ms += ms(t);
    let t = Instant::now();
    let [d1, d2]: [FileDigest; 2] = commit::staged_digests(&staged, out)?
        .try_into()
        .expect("a digest per texture");
    let (width, height) = shapes[0].sizes[0];
    let count = shapes[0].sizes.len() as u32;
    let counts = Counts::new(&prepared.stats, 0);
    let record = |role: &str, path: &Path, texel: &str, digest| TextureRecord {
        role: role.into(),
        file: file_name(path),
        texel: texel.into(),
        digest,
    };
    let sidecar = Sidecar {
        base_roughness: match opts.roughness {
            Some(RoughnessBase::Constant(r)) => Some(r),
            _ => None,
        },
        roughness_input: map_info,
        max_roughness_error: Some(max_error),
        textures: vec![
            record(first_role, first, shapes[0].type_name(), d1),
            record(second_role, second, shapes[1].type_name(), d2),
        ],
        ..layout_sidecar(
            Layout::Roughness,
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
