//! Planning the arm's motions for a 3-finger procedure (parry sweeps) against the
//! independent validator replaying the same plan (dense sampling): both measured in the
//! same run, so their ratio is what to compare across machines.

use arm::plan::Cell;
use criterion::{Criterion, criterion_group, criterion_main};
use shared::{ArmSection, CellGeometry, HandConfig, HandSpec, Instruction};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let (geom, arm) = (CellGeometry::default(), ArmSection::default());
    let hand = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &hand,
    };
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let procedure = [
        Instruction::Turn { delta_mm: 20.0 },
        Instruction::Press { finger: 2 },
        Instruction::Rotate {
            finger: 2,
            to_deg: 200.0,
        },
        Instruction::Turn { delta_mm: -40.0 },
        Instruction::Release { finger: 2 },
        Instruction::Press { finger: 1 },
        Instruction::Rotate {
            finger: 1,
            to_deg: 100.0,
        },
        Instruction::Release { finger: 1 },
    ];
    let plan = cell.plan_procedure(&geom.photo_pose, &start, &procedure, 10.0).unwrap();
    let mut g = c.benchmark_group("arm");
    g.bench_function("plan_procedure (parry sweeps)", |b| {
        b.iter(|| {
            cell.plan_procedure(black_box(&geom.photo_pose), &start, &procedure, 10.0)
                .unwrap()
        })
    });
    g.bench_function("validate_plan (baseline: sampled replay)", |b| {
        b.iter(|| arm::validate::validate_plan(&cell, black_box(&plan), &procedure).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
