//! `hybridsim` command-line tool (thin layer over the library).
fn main() {
    println!("hybridsim");
}
