//! Speed of the synthetic-data renderer: one 640x480 frame with ground truth (render, ideal
//! sensor, instance statistics, without PNG encoding) on one core. Issue 3 asks for at least 10
//! frames/s. Also the Kinect and stereo sensor models, and one frame written as BOP PNGs.
//!
//! `cargo bench --bench synth`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hdf3d::synth::rng::Rng;
use hdf3d::synth::{build_scene, FrameGenerator, LayoutParams, SensorKind};

fn frames(c: &mut Criterion) {
    let images = 200;
    let scene = build_scene(1, 1, &LayoutParams { images });
    let mut group = c.benchmark_group("synth");
    group.throughput(Throughput::Elements(1));
    for sensor in [SensorKind::Ideal, SensorKind::Kinect, SensorKind::Stereo] {
        let mut gen = FrameGenerator::new(640, 480, sensor);
        let mut k = 0usize;
        group.bench_function(format!("frame_640x480_{}", sensor.name()), |b| {
            b.iter(|| {
                let mut rng = Rng::for_stream(1, &[2, 1, k as u64]);
                gen.generate(&scene, k % images, images, &mut rng);
                k += 1;
                gen.gt.len()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
