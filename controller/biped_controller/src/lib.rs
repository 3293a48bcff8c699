//! The walking-controller FMU: this cdylib only exports the `fmi2*` entry points of
//! [`biped_controller_model::ControllerFmu`]; the variables live in `controller/biped-controller-model`,
//! the control law in `controller`.

fmi::export_fmu!(biped_controller_model::ControllerFmu);
