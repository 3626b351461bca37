//! Tests of the hierarchy: brute-force agreement, pieces, joints, neighbours.

use super::*;
use crate::strands::groom::SplitMix64;

fn random_segments(n: usize, seed: u64) -> Vec<Segment> {
    let mut g = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let p0 = Vec3::new(g.f32(), g.f32(), g.f32());
            let d = Vec3::new(g.f32() - 0.5, g.f32() - 0.5, g.f32() - 0.5) * 0.1;
            Segment {
                p0,
                r0: 0.004,
                p1: p0 + d,
                r1: 0.002,
            }
        })
        .collect()
}

#[test]
fn bvh_agrees_with_brute_force() {
    let segs = random_segments(3000, 7);
    let bvh = SegmentBvh::from_segments(segs.clone(), (0..3000).collect());
    let mut g = SplitMix64::new(9);
    for k in 0..600 {
        let origin = Vec3::new(g.f32(), g.f32(), -0.5);
        let dir = match k {
            // Along an axis, from inside the box's x and y slabs: zero direction components.
            500.. => Vec3::Z,
            _ => Vec3::new(g.f32() - 0.5, g.f32() - 0.5, 1.0).normalize(),
        };
        let ray = Ray { origin, dir };
        let brute = segs
            .iter()
            .filter_map(|s| intersect_segment(&ray, s, 0.0, 10.0))
            .map(|h| h.0);
        let brute_t = brute.clone().fold(f32::INFINITY, f32::min);
        let hit = bvh.intersect(&ray, 10.0, NO_SEGMENT);
        assert_eq!(hit.is_some(), brute_t.is_finite());
        if let Some(h) = hit {
            assert!((h.t - brute_t).abs() < 1e-6 && h.h.abs() <= 1.0);
            assert!(bvh.occluded(&ray, 10.0, NO_SEGMENT));
            assert!(!bvh.occluded(&ray, 10.0, NO_SEGMENT) || h.t < 10.0);
        }
        let mut n = 0;
        bvh.for_each_crossing(&ray, 10.0, NO_SEGMENT, |_| n += 1);
        assert_eq!(n, brute.count());
    }
}

#[test]
fn pieces_act_as_their_segment() {
    let line = [
        Vec3::new(0.0, -1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 2.0),
    ];
    let bvh = SegmentBvh::new(&crate::strands::Strands::from_polylines([&line[..]], 0.01));
    assert_eq!(
        (bvh.segment_count, bvh.segments.len()),
        (2, 8),
        "2 m at 1 cm radius: 64 radii a piece"
    );
    let ray = Ray {
        origin: Vec3::new(0.005, 0.3, 5.0),
        dir: -Vec3::Z,
    };
    let hit = bvh.intersect(&ray, 10.0, NO_SEGMENT).unwrap();
    assert!((hit.t - 5.0).abs() < 1e-4 && (hit.h.abs() - 0.5).abs() < 1e-3);
    assert!(
        bvh.intersect(&ray, 10.0, hit.segment).is_none(),
        "every piece of the left segment is skipped"
    );
    let mut crossed = 0;
    bvh.for_each_crossing(&ray, 10.0, NO_SEGMENT, |_| crossed += 1);
    assert_eq!(crossed, 1, "one crossing, not one per piece");
}

/// A ray through the joint of a bent strand crosses one fibre though it passes through both segments; a
/// zigzag strand met at two places segments apart is two crossings.
#[test]
fn a_fibre_is_crossed_once_at_a_joint() {
    let bent = [Vec3::new(-0.1, -0.1, 0.0), Vec3::ZERO, Vec3::new(0.1, -0.1, 0.0)];
    let bvh = SegmentBvh::new(&crate::strands::Strands::from_polylines([&bent[..]], 0.01));
    let through_joint = Ray {
        origin: Vec3::new(0.0, -0.003, 5.0),
        dir: -Vec3::Z,
    };
    let segments_hit = (0..bvh.segments.len())
        .filter(|&i| intersect_segment(&through_joint, &bvh.segments[i], 0.0, 10.0).is_some())
        .map(|i| bvh.parent[i])
        .collect::<std::collections::BTreeSet<_>>();
    assert_eq!(segments_hit.len(), 2, "the ray passes through both segments' caps");
    let mut crossed = 0;
    bvh.for_each_crossing(&through_joint, 10.0, NO_SEGMENT, |_| crossed += 1);
    assert_eq!(crossed, 1);

    let zigzag: Vec<Vec3> = (0..5)
        .map(|i| Vec3::new(0.0, 0.1 * (i % 2) as f32, 0.1 * i as f32))
        .collect();
    let bvh = SegmentBvh::new(&crate::strands::Strands::from_polylines([&zigzag[..]], 0.005));
    let along = Ray {
        origin: Vec3::new(0.0, 0.05, -1.0),
        dir: Vec3::Z,
    };
    let mut crossed = 0;
    bvh.for_each_crossing(&along, 10.0, NO_SEGMENT, |_| crossed += 1);
    assert_eq!(crossed, 4, "four segments, each met once midway");
}

/// A straight strand cannot shadow itself, however it is cut into segments: rays leaving a segment near
/// either joint, in any direction but along the axis, pass its neighbours' overlapping caps.
#[test]
fn a_strand_does_not_shadow_itself_at_its_joints() {
    let line: Vec<Vec3> = (0..5).map(|i| Vec3::new(0.0, i as f32 * 0.1, 0.0)).collect();
    let bvh = SegmentBvh::new(&crate::strands::Strands::from_polylines([&line[..]], 0.01));
    let from = (0..bvh.segments.len() as u32)
        .find(|&i| bvh.parent[i as usize] == 1)
        .unwrap();
    let mut g = SplitMix64::new(5);
    for k in 0..2000 {
        let y = if k % 2 == 0 {
            0.1 + 0.004 * g.f32()
        } else {
            0.2 - 0.004 * g.f32()
        };
        let origin = Vec3::new(0.008 * (2.0 * g.f32() - 1.0), y, 0.0);
        let dir = Vec3::new(2.0 * g.f32() - 1.0, 2.0 * g.f32() - 1.0, 2.0 * g.f32() - 1.0).normalize();
        if dir.y.abs() > 0.95 {
            continue; // along the axis inside the tube: no surface ray leaves that way
        }
        let ray = Ray { origin, dir };
        assert!(!bvh.occluded(&ray, 10.0, from), "{origin} → {dir}");
        assert!(bvh.intersect(&ray, 10.0, from).is_none(), "{origin} → {dir}");
    }
}

/// Two strands laid end to end: a ray leaving the first one's tip is shadowed by the second one's root,
/// although their segment indices are consecutive (neighbours are skipped within a strand only).
#[test]
fn the_next_strand_is_not_a_neighbour() {
    let (a, b) = ([Vec3::ZERO, Vec3::Y * 0.1], [Vec3::Y * 0.1, Vec3::Y * 0.2]);
    let bvh = SegmentBvh::new(&crate::strands::Strands::from_polylines([&a[..], &b[..]], 0.01));
    let from = (0..bvh.segments.len() as u32)
        .find(|&i| bvh.strand[i as usize] == 0)
        .unwrap();
    let ray = Ray {
        origin: Vec3::new(0.0, 0.098, 0.0),
        dir: Vec3::new(0.3, 1.0, 0.0).normalize(),
    };
    assert!(
        bvh.occluded(&ray, 10.0, from),
        "the other strand's root shadows the tip"
    );
}

#[test]
fn offset_is_signed_distance_over_radius() {
    let seg = Segment {
        p0: Vec3::new(0.0, -1.0, 0.0),
        r0: 0.1,
        p1: Vec3::new(0.0, 1.0, 0.0),
        r1: 0.1,
    };
    let bvh = SegmentBvh::from_segments(vec![seg], vec![0]);
    let ray = Ray {
        origin: Vec3::new(0.05, 0.0, 5.0),
        dir: -Vec3::Z,
    };
    let hit = bvh.intersect(&ray, 10.0, NO_SEGMENT).unwrap();
    assert!((hit.t - 5.0).abs() < 1e-5 && (hit.h.abs() - 0.5).abs() < 1e-4);
    let frame = bvh.frame(0, ray.dir);
    assert!((frame.w - Vec3::Z).length() < 1e-6, "local z faces the viewer");
    assert!(bvh.intersect(&ray, 10.0, 0).is_none(), "skipped");
    let miss = Ray {
        origin: Vec3::new(0.11, 0.0, 5.0),
        dir: -Vec3::Z,
    };
    assert!(bvh.intersect(&miss, 10.0, NO_SEGMENT).is_none());
}

/// Evenly spaced parallel strands put centroids exactly on bin boundaries: the build once partitioned by a
/// different rounding than it binned by, got an empty side and recursed until the stack overflowed. Now it
/// builds, and every strand is found.
#[test]
fn evenly_spaced_strands_build() {
    let lines: Vec<Vec<Vec3>> = (0..30)
        .map(|k| {
            let x = -0.015 + 0.001 * k as f32;
            vec![
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x, -0.1, 0.0),
                Vec3::new(x + 0.01, -0.2, 0.0),
            ]
        })
        .collect();
    let strands = crate::strands::Strands::from_polylines(lines.iter().map(Vec::as_slice), 2e-4);
    let bvh = SegmentBvh::new(&strands);
    for k in 0..30 {
        let ray = Ray {
            origin: Vec3::new(-0.015 + 0.001 * k as f32, -0.05, -1.0),
            dir: Vec3::Z,
        };
        assert!(bvh.intersect(&ray, 10.0, NO_SEGMENT).is_some(), "strand {k}");
    }
}
