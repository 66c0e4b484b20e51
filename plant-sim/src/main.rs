//! The `plant-sim` process.
fn main() {
    eprintln!("plant-sim: not implemented yet");
    std::process::exit(1);
}
