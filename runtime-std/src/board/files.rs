//! The board profiles, compiled in from the crate's `boards/*.toml`: links
//! to the cargo config fragments in `boards/` at the repository root, the
//! one source of truth (`cargo package` stores the linked files' text).

/// `(name, TOML text)` of every board profile, in the order of the table in
/// `boards/README.md`.
pub(super) const BOARD_FILES: [(&str, &str); 7] = [
    (
        "jetson-orin-nano",
        include_str!("../../boards/jetson-orin-nano.toml"),
    ),
    (
        "jetson-orin-nx",
        include_str!("../../boards/jetson-orin-nx.toml"),
    ),
    (
        "jetson-agx-orin",
        include_str!("../../boards/jetson-agx-orin.toml"),
    ),
    (
        "jetson-xavier-nx",
        include_str!("../../boards/jetson-xavier-nx.toml"),
    ),
    (
        "raspberry-pi-5",
        include_str!("../../boards/raspberry-pi-5.toml"),
    ),
    (
        "raspberry-pi-4",
        include_str!("../../boards/raspberry-pi-4.toml"),
    ),
    ("rock-5b", include_str!("../../boards/rock-5b.toml")),
];
