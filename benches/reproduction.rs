//! A whole 180 s `mtdpc-sim2` (both controllers: 2 x 180 000 physics steps at 1 kHz,
//! 2 x 18 000 controller samples, channels, therapist, metrics).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use telerehab_sim::reproductions;

fn bench(c: &mut Criterion) {
    let r = reproductions::find("mtdpc-sim2").unwrap();
    let scenario = r.load().unwrap();
    let mut g = c.benchmark_group("reproduction");
    g.sample_size(20);
    g.bench_function("mtdpc_sim2_whole_run", |b| {
        b.iter(|| black_box((r.run)(black_box(&scenario)).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
