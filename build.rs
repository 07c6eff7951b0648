//! Compiles `proto/hdf3d/v1/*.proto` with the pure-Rust `protox` compiler (no `protoc` needed).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let protos = [
        "proto/hdf3d/v1/detections.proto",
        "proto/hdf3d/v1/image.proto",
        "proto/hdf3d/v1/pose.proto",
    ];
    for p in &protos {
        println!("cargo:rerun-if-changed={p}");
    }
    let fds = protox::compile(protos, ["proto"])?;
    prost_build::Config::new().compile_fds(fds)?;
    Ok(())
}
