//! The wire format: protobuf messages generated from `proto/hdf3d/v1/*.proto` at build time.
//! Protobuf stops here: conversions between domain types and wire types live in this module.

/// Generated `hdf3d.v1` messages.
pub mod v1 {
    include!(concat!(env!("OUT_DIR"), "/hdf3d.v1.rs"));
}
