//! The differ itself can fail: a differ that compares an image with itself passes
//! everything.

use image::{Rgb, RgbImage};
use ssro_conformance::diff::{check, diff, output_dir, DiffOptions};

fn gradient() -> RgbImage {
    RgbImage::from_fn(64, 48, |x, y| Rgb([(x * 4) as u8, (y * 5) as u8, 128]))
}

#[test]
fn identical_images_pass() {
    let r = diff(
        "same",
        &gradient(),
        &gradient(),
        DiffOptions {
            tolerance: 0,
            budget: 0.0,
        },
    )
    .unwrap();
    assert!(r.passed && r.differing == 0 && r.max_channel_diff == 0);
}

#[test]
fn a_perturbed_image_fails_and_writes_its_diff() {
    let expected = gradient();
    let mut actual = expected.clone();
    // 1% of pixels changed by 40 levels in one channel.
    for i in 0..31u32 {
        let p = actual.get_pixel_mut((i * 7) % 64, (i * 11) % 48);
        p.0[1] = p.0[1].wrapping_add(40);
    }
    let name = "differ-self-test-perturbed";
    let err = check(
        name,
        &expected,
        &actual,
        DiffOptions {
            tolerance: 3,
            budget: 1e-3,
        },
    )
    .unwrap_err();
    let dir = output_dir().join("failures").join(name);
    for f in [
        "expected.png",
        "difference.png",
        "actual.png",
        "report.json",
    ] {
        assert!(dir.join(f).is_file(), "{f} written");
        assert!(err.to_string().contains(f), "the error names {f}");
    }
    // The difference image marks the changed pixels in full colour, and nothing else.
    let heat = image::open(dir.join("difference.png")).unwrap().to_rgb8();
    let coloured = |p: &Rgb<u8>| p.0[0] != p.0[1] || p.0[1] != p.0[2];
    for i in 0..31u32 {
        let (x, y) = ((i * 7) % 64, (i * 11) % 48);
        assert!(
            coloured(heat.get_pixel(x, y)),
            "changed pixel {x},{y} marked"
        );
    }
    let marked = heat.pixels().filter(|p| coloured(p)).count();
    assert!(
        marked <= 31 * 9,
        "only the changed pixels and their 3x3 marks: {marked}"
    );
    let unchanged = heat.get_pixel(63, 47);
    assert!(!coloured(unchanged), "context stays grey");
}

#[test]
fn differences_within_tolerance_or_budget_pass() {
    let expected = gradient();
    // Each channel alone: a differ that compared only some would pass one of these.
    for channel in 0..3 {
        let mut actual = expected.clone();
        actual
            .pixels_mut()
            .for_each(|p| p.0[channel] = p.0[channel].saturating_add(2));
        let passes = |tolerance, budget| {
            diff("tol", &expected, &actual, DiffOptions { tolerance, budget })
                .unwrap()
                .passed
        };
        assert!(passes(2, 0.0), "channel {channel}: within the tolerance");
        assert!(!passes(1, 0.5), "channel {channel}: beyond the tolerance");
    }
    let mut one = expected.clone();
    one.put_pixel(3, 3, Rgb([255, 0, 0]));
    assert!(
        diff(
            "budget",
            &expected,
            &one,
            DiffOptions {
                tolerance: 0,
                budget: 1.0 / 3072.0
            }
        )
        .unwrap()
        .passed
    );
    assert!(
        !diff(
            "budget",
            &expected,
            &one,
            DiffOptions {
                tolerance: 0,
                budget: 0.0
            }
        )
        .unwrap()
        .passed
    );
    assert!(diff(
        "size",
        &expected,
        &RgbImage::new(2, 2),
        DiffOptions {
            tolerance: 0,
            budget: 1.0
        }
    )
    .is_err());
}
