//! The roughness layout's bake (`--layout roughness`): a normal texture and a perceptual
//! roughness texture whose every MIP level carries the variance of the normals it averages
//! (SPEC section 8), for engines that shade a metallic-roughness material. The chain is the
//! pair's (same decode, checks and filtering); what differs is the export and the writing:
//! both textures are encoded whole, then written by one thread each.

use std::path::Path;
use std::time::Instant;

use lean_core::Error;
use lean_core::input;
use lean_core::layout::Layout;
use lean_core::roughness::{self, BaseRoughness, OrmLevels, RoughnessMap};
use lean_format::sidecar::{Counts, InputInfo, LayoutSidecar, TextureRecord};

use crate::atomic::Staged;
use crate::bake::{
    BakeFailure, BakeReport, RoughnessBase, Started, file_name, generator, input_hash, ms,
    prepare_bytes, skipped_report, stage_sidecar, staged_digest,
};

/// The base roughness the options name, with the record of the file it came from and an
/// ORM texture's other channels: the file read, hashed, checked to be the normal map's size
/// (from the headers, before decoding it) and decoded.
fn base_roughness(job: &Started<'_>) -> Result<Base, Error> {
    let base = job
        .opts
        .roughness
        .as_ref()
        .expect("checked: the layout has a base");
    let path = match base {
        RoughnessBase::Constant(r) => {
            return Ok(Base {
                roughness: BaseRoughness::Constant(*r),
                file: None,
                orm: None,
            });
        }
        RoughnessBase::Map(p) | RoughnessBase::Orm(p) => p,
    };
    let bytes = input::read_input(path)?;
    let dims = input::dimensions(&bytes, path).map_err(|e| e.with_path(path))?;
    if let Some(n) = job
        .dims
        .filter(|n| (n.width, n.height) != (dims.width, dims.height))
    {
        return Err(Error::invalid(
            base.param(),
            format!(
                "is {}x{} and the normal map {}x{}: they must be the same size",
                dims.width, dims.height, n.width, n.height
            ),
        )
        .with_path(path));
    }
    let (sha256, image) = rayon::join(|| input_hash(&bytes), || input::decode(&bytes, path));
    let image = image.map_err(|e| e.with_path(path))?;
    let orm = match base {
        RoughnessBase::Orm(_) => {
            Some(OrmLevels::from_image(&image).map_err(|e| e.with_path(path))?)
        }
        _ => None,
    };
    let map = RoughnessMap::from_image(&image).map_err(|e| e.with_path(path))?;
    Ok(Base {
        roughness: BaseRoughness::Map(map),
        file: Some(InputInfo {
            file: file_name(path),
            sha256,
        }),
        orm,
    })
}

/// What [`base_roughness`] found.
struct Base {
    roughness: BaseRoughness,
    /// The file it came from.
    file: Option<InputInfo>,
    /// An ORM texture's occlusion and metallic, every level.
    orm: Option<OrmLevels>,
}

/// Bake `job` in the roughness layout.
pub(crate) fn bake(job: Started<'_>) -> Result<BakeReport, BakeFailure> {
    let base = base_roughness(&job)?;
    let Started {
        input,
        out,
        opts,
        containers: (c1, c2),
        bytes,
        mut timings,
        start,
        ..
    } = job;
    let map_sha = base.file.as_ref().map(|m| m.sha256.as_str());
    if opts.skip_unchanged {
        let id = opts.bake_id(&input_hash(&bytes), map_sha);
        if let Some(report) = skipped_report(input, out, &id, start) {
            return Ok(report);
        }
    }
    // Every level is exported, so nothing goes to a sink: the chain keeps level 1.
    let prepared = prepare_bytes(input, &bytes, opts, &mut timings, None)?;
    drop(bytes);
    let id = opts.bake_id(&prepared.bytes_hash, map_sha);

    let t = Instant::now();
    let levels = roughness::export(&prepared.chain, &base.roughness).map_err(|e| {
        match opts.roughness.as_ref().and_then(|b| b.file()) {
            Some(map) => e.with_path(map),
            None => e.with_path(input),
        }
    })?;
    let textures = roughness::textures(&levels, opts.format, opts.decode.y, base.orm.as_ref());
    drop(levels);
    timings.pack_ms += ms(t);

    let t = Instant::now();
    let (normal, rough) = (&textures.normal, &textures.roughness);
    let [first_role, second_role] = opts.roles();
    let stamps = opts.stamps(&id, 1.0);
    let (first, second) = rayon::join(
        || {
            let mut s = Staged::new();
            s.stage(&out.lean1, |w| {
                c1.write_plain(normal, first_role, &stamps[0], w)
            })
            .map(|_| s)
        },
        || {
            let mut s = Staged::new();
            s.stage(&out.lean2, |w| {
                c2.write_plain(rough, second_role, &stamps[1], w)
            })
            .map(|_| s)
        },
    );
    let mut staged = Staged::new();
    staged.absorb(first?);
    staged.absorb(second?);
    let (d1, d2) = rayon::join(
        || staged_digest(&staged, &out.lean1),
        || staged_digest(&staged, &out.lean2),
    );
    let top = &normal.levels[0];
    let (width, height, count) = (top.width, top.height, normal.levels.len() as u32);
    let counts = Counts::new(&prepared.stats, 0);
    let record = |role: &str, path: &Path, texel: &str, digest| TextureRecord {
        role: role.into(),
        file: file_name(path),
        texel: texel.into(),
        digest,
    };
    let sidecar = LayoutSidecar {
        layout_version: lean_core::LAYOUT_VERSION,
        generator: generator(),
        layout: Layout::Roughness,
        format: opts.format,
        input_y_convention: opts.decode.y,
        normal_y_convention: opts.decode.y,
        wrap: opts.edge,
        z_min: opts.decode.z_min,
        width,
        height,
        levels: count,
        base_roughness: match opts.roughness {
            Some(RoughnessBase::Constant(r)) => Some(r),
            _ => None,
        },
        roughness_input: base.file,
        max_roughness_error: Some(textures.max_error),
        textures: vec![
            record(first_role, &out.lean1, normal.type_name(), d1?),
            record(second_role, &out.lean2, rough.type_name(), d2?),
        ],
        input: InputInfo {
            file: file_name(input),
            sha256: prepared.bytes_hash.clone(),
        },
        counts,
        bake_id: id.to_hex(),
    };
    stage_sidecar(&mut staged, &out.sidecar(), &sidecar)?;
    staged.commit()?;
    timings.write_ms += ms(t);
    timings.total_ms = ms(start);

    Ok(BakeReport {
        max_roughness_error: Some(textures.max_error),
        counts,
        findings: prepared.findings,
        timings,
        ..BakeReport::outline(
            input,
            out,
            Layout::Roughness,
            id.to_hex(),
            (width, height, count),
            opts.format,
        )
    })
}
