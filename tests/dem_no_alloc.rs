//! A time step does not touch the heap once the neighbour lists are built: a counting global
//! allocator sees no allocation over 300 steps of a confined dense sample (contacts between
//! all Voronoi neighbours, pressure-controlled walls), run on a 2-thread rayon pool. Rebuilds
//! of the lists do allocate; the window is chosen without one (asserted).
//!
//! Only allocations made on the stepping threads (the test's own and the pool's workers) are
//! counted: the test harness's threads may allocate at any moment and are not the kernel.

use micro_dem::boundary::setup::{Biaxial, BiaxialParams};
use micro_dem::contact::ContactLaw;
use micro_dem::generate::{Region, dense_specimen};
use micro_dem::geometry::Vec2;
use micro_dem::integrate::Scheme;
use micro_dem::sim::{G_PER_CM3, ParticleSet, Sim, SimConfig};
use rand::SeedableRng;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // const-initialized, so reading it never allocates (and never re-enters the allocator)
    static TRACKED: Cell<bool> = const { Cell::new(false) };
}

fn count_if_tracked() {
    if TRACKED.try_with(|t| t.get()).unwrap_or(false) {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count_if_tracked();
        unsafe { System.alloc(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new_size: usize) -> *mut u8 {
        count_if_tracked();
        unsafe { System.realloc(p, l, new_size) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn steps_without_rebuild_do_not_allocate() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let t = dense_specimen(
        &Region::Rectangle {
            min: Vec2::zeros(),
            max: Vec2::new(16.0, 25.0),
        },
        1.0,
        1.0,
        &mut rng,
    )
    .unwrap();
    let bx = Biaxial::new(
        [0.0, 0.0, 16.0, 25.0],
        &BiaxialParams {
            pressure: 1.0,
            velocity: 5.0,
            ramp_time: 1e-3,
            hold_time: 0.0,
            thickness: 2.0,
            density: 7.85 * G_PER_CM3,
            damping: 0.05,
        },
    );
    for scheme in [Scheme::Verlet, Scheme::Gear] {
        let cfg = SimConfig {
            law: ContactLaw {
                e_p: 100.0,
                gamma_n: 1e5,
                gamma_t: 1e5,
                mu: 0.3,
            },
            dt: if scheme == Scheme::Gear { 2.5e-7 } else { 1e-6 },
            scheme,
            skin: 0.5,
            gravity: Vec2::new(0.0, -981.0),
            blowup_overlap: 0.2,
        };
        let mut sim = Sim::new(
            ParticleSet::from_polygons(&t.cells, 5.0 * G_PER_CM3),
            bx.walls.clone(),
            cfg,
        );
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .start_handler(|_| TRACKED.with(|t| t.set(true)))
            .build()
            .unwrap();
        TRACKED.with(|t| t.set(true));
        pool.install(|| {
            for _ in 0..100 {
                sim.step().unwrap();
            }
            let builds = sim.list_builds();
            let before = ALLOCS.load(Ordering::SeqCst);
            for _ in 0..300 {
                sim.step().unwrap();
            }
            let after = ALLOCS.load(Ordering::SeqCst);
            // the counter itself must see a tracked allocation, or the zero proves nothing
            let probe = std::hint::black_box(vec![0u8; 16]);
            assert_eq!(
                ALLOCS.load(Ordering::SeqCst),
                after + 1,
                "counter saw nothing"
            );
            drop(probe);
            assert_eq!(sim.list_builds(), builds, "no rebuild in the window");
            assert!(sim.contacts().count() > 500);
            assert_eq!(
                after - before,
                0,
                "{scheme:?}: allocations during 300 steps"
            );
        });
    }
}
