//! The `controller-node` process.
fn main() {
    eprintln!("controller-node: not implemented yet");
    std::process::exit(1);
}
