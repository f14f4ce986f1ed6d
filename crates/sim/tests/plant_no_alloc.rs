//! The plant's own integrators do not allocate per step (issue 17: fixed buffers), while
//! rapier's pipeline does (the reason it is not used as the counting baseline).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::Vector3;
use telerehab_sim::robot::{Device, Integrator, MultibodyArm, PlantOptions};

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|n| n.set(n.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCS.with(|n| n.get());
    f();
    ALLOCS.with(|n| n.get()) - before
}

fn arm(d: Device, integrator: Integrator) -> MultibodyArm {
    let opts = PlantOptions {
        integrator,
        ..d.plant_options()
    };
    MultibodyArm::new(&d.description(&[]).unwrap(), opts).unwrap()
}

#[test]
fn the_own_integrators_step_without_allocating() {
    for d in Device::ALL {
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            let mut a = arm(d, integrator);
            let n = a.ndofs();
            let tau = vec![0.5; n];
            // Into the limits too (the impulse path), and with an end-effector force.
            let count = allocations_in(|| {
                for k in 0..3000 {
                    let f = Vector3::new(2.0, -1.0, 0.5) * (k as f64 * 0.01).sin();
                    a.step(&tau, f).unwrap();
                    let _ = (a.x(), a.xd(), a.kinetic_energy(), a.potential_energy());
                }
            });
            assert_eq!(count, 0, "{} {integrator:?}: {count} allocations", d.name());
            assert!(a.q().iter().all(|v| v.is_finite()));
        }
    }
    // The counter works: rapier's pipeline allocates in its steps.
    let mut r = arm(Device::Planar2, Integrator::Rapier);
    let count = allocations_in(|| {
        for _ in 0..10 {
            r.step(&[0.1, 0.0], Vector3::zeros()).unwrap();
        }
    });
    assert!(
        count > 0,
        "the counting allocator sees rapier's allocations"
    );
}
