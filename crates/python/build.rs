//! An extension module leaves Python's symbols for the interpreter to provide; macOS's
//! linker must be told so (elsewhere this does nothing).

fn main() {
    pyo3_build_config::add_extension_module_link_args();
}
