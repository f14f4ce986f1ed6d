//! A counting global allocator proves that the trilateral mirror-therapy laws of \[mirror\]
//! (the GVF, the three sites) and its stability checker allocate nothing, on every path
//! (non-finite inputs included).

mod common;

use common::bytes_allocated_by;
use nalgebra::Vector2;
use telerehab_core::Law;
use telerehab_core::stability::{TrilateralParams, trilateral_check};
use telerehab_core::therapy::{
    DeadZone, FunctionalSite, FunctionalSiteConfig, GuidanceFixture, GvfConfig, GvfInput,
    ImpairedSite, ImpairedSiteConfig, Impedance, MirrorMap, SiteInput, SitePacket, TherapistSite,
    TherapistSiteConfig,
};

fn z(m: f64, b: f64, k: f64) -> Impedance {
    Impedance::mbk(m, b, k).unwrap()
}

#[test]
fn the_counter_sees_an_allocation() {
    let n = bytes_allocated_by(|| {
        let v: Vec<u8> = Vec::with_capacity(64);
        std::hint::black_box(v);
    });
    assert!(n >= 64);
}

#[test]
fn mirror_laws_allocate_nothing_per_step() {
    let beta = MirrorMap::<2>::new([-1.0, 1.0]).unwrap();
    let gvf = GvfConfig::new(0.005, 350.0, 400.0).unwrap();
    let mut fixtures = [
        GuidanceFixture::<2>::new(gvf),
        GuidanceFixture::<2>::new(gvf.with_dead_zone(DeadZone::Soft)),
        GuidanceFixture::<2>::new(gvf.with_adaptation(5000.0, 0.001).unwrap()),
    ];
    let rest = SitePacket::at_rest(Vector2::zeros());
    let mut t = TherapistSite::new(
        TherapistSiteConfig {
            local: z(0.5, 20.0, 20.0),
            feedback: z(0.1, 10.0, 150.0),
        },
        Vector2::zeros(),
        rest,
    );
    let mut f = FunctionalSite::new(
        FunctionalSiteConfig {
            local: z(0.5, 20.0, 10.0),
            coupling: z(0.1, 20.0, 250.0),
            mirror: beta,
        },
        Vector2::zeros(),
        rest,
    );
    let mut p = ImpairedSite::new(
        ImpairedSiteConfig {
            local: z(0.5, 45.0, 5.0),
            mirror: beta,
            gvf,
        },
        Vector2::zeros(),
        rest,
    );
    let bytes = bytes_allocated_by(|| {
        for k in 0..10_000 {
            let s = k as f64 * 1e-3;
            let x = Vector2::new(0.05 * s.sin(), 0.05 * s.cos());
            let bad = if k % 97 == 0 { f64::NAN } else { 1.0 };
            let g = GvfInput {
                x_des: x * 0.5,
                x: x * bad,
                kappa_request: 300.0 + 0.02 * k as f64,
            };
            for fx in fixtures.iter_mut() {
                std::hint::black_box(Law::step(fx, &g));
                std::hint::black_box(Law::telemetry(fx));
            }
            let input = SiteInput {
                x,
                v: x * 0.1,
                f_h: x * (2.0 * bad),
                remote: SitePacket::at_rest(-x),
                kappa_request: 380.0,
            };
            std::hint::black_box(Law::step(&mut t, &input));
            std::hint::black_box(Law::step(&mut f, &input));
            std::hint::black_box(Law::step(&mut p, &input));
            std::hint::black_box(Law::telemetry(&p));
        }
    });
    assert_eq!(bytes, 0, "mirror laws allocated {bytes} bytes");
}

#[test]
fn the_trilateral_checker_allocates_nothing() {
    let params = TrilateralParams {
        therapist_arm: z(1.0, 10.0, 300.0),
        therapist_local: z(0.5, 2.0, 20.0),
        feedback: z(0.1, 2.0, 150.0),
        pfl_arm: z(1.0, 6.0, 20.0),
        pfl_local: z(0.5, 2.0, 10.0),
        pfl_coupling: z(0.1, 2.0, 250.0),
        pil_arm: z(1.0, 6.0, 20.0),
        pil_local: z(0.5, 2.0, 5.0),
        kappa_min: 350.0,
        kappa_max: 400.0,
    };
    let bytes = bytes_allocated_by(|| {
        std::hint::black_box(trilateral_check(&params, 0.2).unwrap());
    });
    assert_eq!(bytes, 0);
}
