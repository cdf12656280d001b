//! Asteroid population data for rubble: a checksum-verified data manifest ([`manifest`]), a
//! parser for the Asteroid Lightcurve Database summary table ([`lcdb`]) and the documented
//! selections behind the paper's spin/size figures ([`select`]).
//!
//! The LCDB file itself is never committed; [`manifest::Manifest::locate`] finds and verifies it.

pub mod lcdb;
pub mod manifest;
pub mod select;

pub use lcdb::{
    BinaryFlag, LcdbError, LcdbRecord, LcdbTable, LimitFlag, PeriodFlag, Quality, QualityModifier,
    RowError, TumblerCode, TumblerRule,
};
pub use manifest::{DataError, LocatedFile, Manifest, ManifestEntry, DATA_DIR_ENV};
pub use select::{
    binaries_quality3, spin_size_all, tc3, tumblers_below, Selection, SpinSizeCut, SpinSizePoint,
};

/// Path of the manifest shipped with this crate.
pub fn default_manifest_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data-manifest.toml")
}
