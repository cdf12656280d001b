//! Colours named after the paper's captions, so figure code says what a colour *means*.

/// 8-bit sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// All asteroids on spin/size plots (Fig. 1: neutral so binaries and tumblers stand out).
pub const ALL_ASTEROIDS: Rgb = Rgb(70, 110, 175);
/// Binaries: "Binaries are called out in green" (Fig. 1, Fig. 13).
pub const BINARIES: Rgb = Rgb(20, 150, 50);
/// Tumblers: "tumblers in red" (Fig. 1, Fig. 14).
pub const TUMBLERS: Rgb = Rgb(210, 30, 30);
/// Highlighted single objects (e.g. 2008 TC3).
pub const HIGHLIGHT: Rgb = Rgb(255, 190, 0);
/// Reference lines (spin barrier, escape limit).
pub const REFERENCE: Rgb = Rgb(0, 0, 0);
/// Neutral grey (damping-time lines, guides).
pub const GUIDE: Rgb = Rgb(110, 110, 110);
/// Contacts in tension (force-chain figure: "in tension (green)").
pub const TENSION: Rgb = Rgb(20, 150, 50);
/// Contacts in compression ("in compression (red)").
pub const COMPRESSION: Rgb = Rgb(210, 30, 30);
/// Non-cohesive control run ("the orange line represents ... the non-cohesive system").
pub const NON_COHESIVE: Rgb = Rgb(240, 140, 0);

/// Layer counts L1–L4 in the bridge pull figure: "red, green, blue, and grey respectively" (Fig. 4).
pub const LAYER_SERIES: [Rgb; 4] = [
    Rgb(210, 30, 30),
    Rgb(20, 150, 50),
    Rgb(0, 70, 220),
    Rgb(130, 130, 130),
];
/// "The purple-dashed line is a guide to the eye" (Fig. 4's 2.3 N/m slope).
pub const SLOPE_GUIDE: Rgb = Rgb(150, 60, 190);

/// Series colours in the order the spin-up figure's caption lists them: blue, red, green,
/// black, orange, magenta, brown, cyan (Bond numbers 20, 15, 10, 1, 0.1, 0.01, 0.001, 0).
pub const SERIES: [Rgb; 8] = [
    Rgb(0, 70, 220),
    Rgb(210, 30, 30),
    Rgb(20, 150, 50),
    Rgb(0, 0, 0),
    Rgb(240, 140, 0),
    Rgb(200, 0, 200),
    Rgb(140, 80, 30),
    Rgb(0, 180, 200),
];

/// Strength-limit curves (distinct, print-safe): weakest to strongest.
pub const STRENGTH: [Rgb; 5] = [
    Rgb(0, 0, 0),
    Rgb(150, 60, 190),
    Rgb(0, 120, 200),
    Rgb(230, 120, 0),
    Rgb(170, 20, 60),
];
