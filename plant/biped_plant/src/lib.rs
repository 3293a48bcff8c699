//! The biped plant FMU: this cdylib only exports the `fmi2*` entry points (co-simulation and
//! Model Exchange) of
//! [`biped_plant_model::PlantFmu`]; the variables live in `plant/biped-plant-model`,
//! the physics in `plant`.

fmi::export_fmu!(biped_plant_model::PlantFmu, model_exchange);
