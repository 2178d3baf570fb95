//! The tail every layout's bake shares once its textures are staged: their digests, the
//! sidecar staged beside them, one commit of everything, and the times taken; and the check
//! that makes a bake unnecessary (`--skip-unchanged`).

use std::path::Path;
use std::time::Instant;

use lean_core::Error;
use lean_format::bake_id::BakeId;
use lean_format::digest::FileDigest;
use lean_format::sidecar::Sidecar;
use serde::Serialize;

use crate::atomic::Staged;
use crate::outputs::Outputs;
use crate::report::{Timings, ms};

/// Stage the (sealed) sidecar beside the staged textures, rename everything into place, and
/// take the write and total times (`write_start`: when writing began; `start`: the bake's
/// start).
pub(crate) fn finish(
    mut staged: Staged,
    out: &Outputs,
    sidecar: &impl Serialize,
    timings: &mut Timings,
    (write_start, start): (Instant, Instant),
) -> Result<(), Error> {
    stage_sidecar(&mut staged, &out.sidecar(), sidecar)?;
    staged.commit()?;
    timings.write_ms += ms(write_start);
    timings.total_ms = ms(start);
    Ok(())
}

/// The digests of every texture's staged temporary as written, read back from the page
/// cache, one thread each.
pub(crate) fn staged_digests(staged: &Staged, out: &Outputs) -> Result<Vec<FileDigest>, Error> {
    use rayon::prelude::*;
    out.textures()
        .par_iter()
        .map(|dest| {
            let tmp = staged.temporary(dest).expect("staged before its digest");
            FileDigest::of_file(tmp).map_err(|e| Error::Io(e).with_path(dest))
        })
        .collect()
}

/// Stage a sidecar (pretty JSON and a newline) at `path`.
fn stage_sidecar(staged: &mut Staged, path: &Path, sidecar: &impl Serialize) -> Result<(), Error> {
    let json = serde_json::to_vec_pretty(sidecar).expect("sidecar serialises");
    staged.stage(path, |w| {
        use std::io::Write;
        w.write_all(&json)?;
        w.write_all(b"\n")?;
        Ok(())
    })
}

/// A file's name as a sidecar records it (relative to the sidecar).
pub(crate) fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The sidecar of outputs that a bake with id `id` would write again byte for byte: they
/// verify, carry that id, and have the names asked for.
pub(crate) fn up_to_date(out: &Outputs, id: &BakeId) -> Option<Sidecar> {
    use crate::identity::FileKey;
    let verified = lean_format::outputs::verify(out.first()).ok()?;
    let same_files = verified.textures.len() == out.textures().len()
        && verified
            .textures
            .iter()
            .zip(out.textures())
            .all(|(a, b)| FileKey::of(a).same(&FileKey::of(b)));
    (verified.bake_id == id.to_hex() && same_files).then_some(verified.sidecar_contents)
}
