//! The core's errors and findings name its parameters, never a front end's flags: each
//! out-of-range value is an `Error::Invalid` carrying the `Param`, and each finding that an
//! option answers carries that option as a `Remedy`.

use glam::Vec3;
use lean_core::input::{RawImage, Samples, SourceInfo};
use lean_core::mip::{EdgeMode, LeanChain, Precision};
use lean_core::normal::{DecodeOptions, NormalMap};
use lean_core::storage::{PackOptions, StorageFormat};
use lean_core::validate::{self, CheckOptions, Remedy};
use lean_core::{Error, Param};

fn param_of(e: &Error) -> Option<Param> {
    match e {
        Error::Invalid { param, .. } => Some(*param),
        Error::WithPath { source, .. } => param_of(source),
        _ => None,
    }
}

fn rgb(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> RawImage {
    RawImage {
        width: w,
        height: h,
        channels: 3,
        channel_names: Vec::new(),
        samples: Samples::U8((0..w * h).flat_map(|i| f(i % w, i / w)).collect()),
        info: SourceInfo {
            container: "png",
            bit_depth: 8,
            ..SourceInfo::default()
        },
    }
}

#[test]
fn out_of_range_values_are_invalid_parameters_named_by_the_api() {
    let map = NormalMap::from_fn(8, 8, |x, _| Vec3::new(x as f32 * 0.1, 0.0, 1.0));
    let chain = LeanChain::build(&map, EdgeMode::Wrap, Precision::F32);
    let cases: Vec<(Error, Param, &str)> = vec![
        (
            StorageFormat::Rgba8Unorm
                .check_scale(Some(0.0))
                .unwrap_err(),
            Param::Scale,
            "scale 0 must be a positive number",
        ),
        (
            StorageFormat::Rgba16F.check_scale(Some(2.0)).unwrap_err(),
            Param::Scale,
            "scale 2: rgba16f stores moments unscaled",
        ),
        (
            // The map's largest slope is 0.7: a scale of 0.1 would clip.
            StorageFormat::Rgba8Unorm
                .pack_chain(
                    &chain,
                    &PackOptions {
                        scale: Some(0.1),
                        base_variance: 0.0,
                    },
                )
                .unwrap_err(),
            Param::Scale,
            "scale 0.1 is below the largest slope",
        ),
        (
            StorageFormat::Rgba16F
                .pack_chain(
                    &chain,
                    &PackOptions {
                        scale: None,
                        base_variance: f64::NAN,
                    },
                )
                .unwrap_err(),
            Param::BaseVariance,
            "base_variance NaN must be finite and non-negative",
        ),
        (
            DecodeOptions {
                z_min: 2.0,
                ..DecodeOptions::default()
            }
            .check()
            .unwrap_err(),
            Param::ZMin,
            "z_min 2 must be in (0, 1)",
        ),
        (
            lean_core::height::check_scale(-4.0).unwrap_err(),
            Param::HeightScale,
            "height_scale -4 must be a positive number",
        ),
    ];
    for (e, param, start) in cases {
        assert_eq!(param_of(&e), Some(param), "{e}");
        assert_eq!(e.code(), "parameter");
        let text = e.to_string();
        assert!(text.starts_with(start), "{text:?} starts with {start:?}");
        assert!(!text.contains("--"), "{text:?} names a flag");
    }
}

#[test]
fn findings_that_an_option_answers_carry_it_and_name_no_flag() {
    let check = CheckOptions::default();
    // A varying grey image: a height map.
    let grey = rgb(16, 16, |x, y| [((x * 13 + y * 7) % 256) as u8; 3]);
    let findings = validate::check_raw(&grey, &check);
    let height = findings.iter().find(|f| f.code == "height-map").unwrap();
    assert_eq!(height.remedy, Some(Remedy::FromHeight));
    // A tag on the file: answered by reading as linear without the warning.
    let mut tagged = rgb(4, 4, |_, _| [128, 128, 255]);
    tagged.info.srgb_tag = Some("sRGB chunk".into());
    let findings = validate::check_raw(&tagged, &check);
    let tag = findings.iter().find(|f| f.code == "srgb-tagged").unwrap();
    assert_eq!(tag.remedy, Some(Remedy::AssumeLinear));
    for f in validate::check_raw(&grey, &check).iter().chain(&findings) {
        assert!(!f.message.contains("--"), "{}: {}", f.code, f.message);
    }
    // The Y-convention remedy is tested on real maps, through the CLI
    // (leanbake/tests/validation.rs).
}
