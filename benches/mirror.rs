//! Loop latency of the trilateral mirror-therapy laws of \[mirror\] (the GVF, one site step),
//! the full trilateral stability check, and one simulated second of `mirror-til`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector2;
use telerehab::paper_laws;
use telerehab_core::stability::{TrilateralParams, trilateral_check};
use telerehab_core::therapy::{
    GvfConfig, ImpairedSite, ImpairedSiteConfig, Impedance, MirrorMap, SiteInput, SitePacket,
};
use telerehab_sim::reproductions::find;
use telerehab_sim::runner::mirror::{MirrorSim, run_mirror};
use telerehab_sim::scenario::Scenario;

fn z(m: f64, b: f64, k: f64) -> Impedance {
    Impedance::mbk(m, b, k).unwrap()
}

fn laws(c: &mut Criterion) {
    // The GVF set-up is shared with benches/peers.rs and the flop counter
    // (telerehab::paper_laws).
    let (mut g, inputs) = paper_laws::gvf_n2();
    let mut k = 0usize;
    c.bench_function("gvf_step_n2", |b| {
        b.iter(|| {
            let (xd, x) = &inputs[k & 7];
            k = k.wrapping_add(1);
            black_box(g.step(black_box(xd), black_box(x), paper_laws::GVF_KAPPA_REQUEST))
        })
    });
    let beta = MirrorMap::<2>::new([-1.0, 1.0]).unwrap();
    let mut site = ImpairedSite::new(
        ImpairedSiteConfig {
            local: z(0.5, 45.0, 5.0),
            mirror: beta,
            gvf: GvfConfig::new(0.005, 350.0, 400.0).unwrap(),
        },
        Vector2::zeros(),
        SitePacket::at_rest(Vector2::zeros()),
    );
    c.bench_function("pil_site_step_n2", |b| {
        b.iter(|| {
            let (xd, x) = &inputs[k & 7];
            k = k.wrapping_add(1);
            let input = SiteInput {
                x: *x,
                v: *xd * 0.1,
                f_h: *x * 3.0,
                remote: SitePacket::at_rest(*xd),
                kappa_request: 380.0,
            };
            black_box(site.step(black_box(&input)))
        })
    });
    let p = TrilateralParams {
        therapist_arm: z(1.0, 10.0, 300.0),
        therapist_local: z(0.5, 20.0, 20.0),
        feedback: z(0.1, 10.0, 150.0),
        pfl_arm: z(1.0, 6.0, 20.0),
        pfl_local: z(0.5, 20.0, 10.0),
        pfl_coupling: z(0.1, 20.0, 250.0),
        pil_arm: z(1.0, 6.0, 20.0),
        pil_local: z(0.5, 45.0, 5.0),
        kappa_min: 350.0,
        kappa_max: 400.0,
    };
    c.bench_function("trilateral_check", |b| {
        b.iter(|| black_box(trilateral_check(black_box(&p), 0.2)))
    });
}

fn one_second(c: &mut Criterion) {
    let Scenario::Mirror(s) = find("mirror-til").unwrap().load().unwrap() else {
        unreachable!("mirror-til is a mirror scenario")
    };
    let mut sim = MirrorSim::from_scenario(&s);
    sim.duration = 1.0;
    c.bench_function("mirror_til_one_simulated_second", |b| {
        b.iter(|| black_box(run_mirror(black_box(&sim)).unwrap().t.len()))
    });
}

criterion_group!(benches, laws, one_second);
criterion_main!(benches);
