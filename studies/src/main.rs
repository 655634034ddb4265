fn main() {
    let argv: Vec<String> = std::env::args().collect();
    std::process::exit(rodr_study::cli::main(&argv));
}
