//! One file per subcommand: its clap `Args` and its `run`, which returns the exit code.

pub mod area;
pub mod bench;
pub mod common;
pub mod compare;
pub mod export;
pub mod render;
pub mod reproduce;
pub mod rtl;
pub mod scenes;
pub mod serve;
pub mod simulate;
pub mod stress;
pub mod sweep;
pub mod throughput;
pub mod units;
pub mod vectors;
pub mod verify;

/// Joins an error chain into one sentence: "outer: inner: root".
pub fn one_sentence(e: &anyhow::Error) -> String {
    let mut s = String::new();
    for (i, cause) in e.chain().enumerate() {
        let text = cause.to_string();
        // Many errors quote their source in their own message; say it once.
        if i > 0 && s.contains(&text) {
            continue;
        }
        if i > 0 {
            s.push_str(": ");
        }
        s.push_str(&text);
    }
    // One line even when a message quotes input holding control characters (a scene-file key
    // with "\n" in it, found by fuzzing): escape them.
    s.chars()
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect()
}
