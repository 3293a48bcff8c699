//! The connections from one member's outputs to the other's inputs, made by name, and their
//! transfer at an exchange.

use crate::error::{CosimError, Result};
use crate::member::Member;
use crate::{Connection, Side};
use fmi::vars::{Causality, VarType};

/// Connections from one unit's outputs to the other's inputs.
#[derive(Default)]
pub(crate) struct Links {
    /// Indices into the source's Real output cache; [`Links::poll_sources`] makes
    /// them the first polled outputs of the source, in this order.
    real_src: Vec<usize>,
    real_dst: Vec<u32>,
    int_src: Vec<u32>,
    int_dst: Vec<u32>,
    bool_src: Vec<u32>,
    bool_dst: Vec<u32>,
}

impl Links {
    pub(crate) fn build(src: &Member, dst: &Member, from: Side, list: &mut Vec<Connection>) -> Result<Links> {
        let mut l = Links::default();
        for v in &src.md.variables {
            if v.causality != Causality::Output {
                continue;
            }
            let Some(d) = dst.md.variable(&v.name) else { continue };
            if d.causality != Causality::Input {
                continue;
            }
            if d.ty != v.ty {
                return Err(CosimError::Connection(format!(
                    "cannot connect {} output {} ({}) to {} input {} ({}): the types differ",
                    src.name,
                    v.name,
                    v.ty.name(),
                    dst.name,
                    d.name,
                    d.ty.name()
                )));
            }
            match v.ty {
                VarType::Real => {
                    l.real_src.push(src.outputs[&v.name].1);
                    l.real_dst.push(d.vr);
                }
                VarType::Integer => {
                    l.int_src.push(v.vr);
                    l.int_dst.push(d.vr);
                }
                VarType::Boolean => {
                    l.bool_src.push(v.vr);
                    l.bool_dst.push(d.vr);
                }
                VarType::String => continue,
            }
            list.push(Connection { from, name: v.name.clone(), ty: v.ty.name() });
        }
        Ok(l)
    }

    /// Makes the connected Real outputs the first polled outputs of `src` (it
    /// polls none yet), so that [`Links::transfer`] sends a prefix of its `polled`.
    pub(crate) fn poll_sources(&self, src: &mut Member) {
        for (k, &i) in self.real_src.iter().enumerate() {
            let p = src.poll(i);
            debug_assert_eq!(p, k, "the connected outputs must be polled first");
        }
    }

    /// Sends the source's polled Real outputs that are connected (read at its
    /// last poll; no copy) and reads its Integer and Boolean ones into the
    /// destination's inputs. `discrete`: also the Integer and Boolean connections.
    pub(crate) fn transfer(&self, src: &Member, dst: &mut Member, discrete: bool) -> Result<()> {
        if !self.real_dst.is_empty() {
            let st = dst.inst.get_mut().set_real(&self.real_dst, &src.polled[..self.real_dst.len()]);
            dst.check("fmi2SetReal of the connected inputs", st)?;
        }
        if discrete && !self.int_src.is_empty() {
            let v = src.inst.borrow_mut().get_integer(&self.int_src);
            let v = v.map_err(|st| src.err("fmi2GetInteger of the connected outputs", st))?;
            let st = dst.inst.get_mut().set_integer(&self.int_dst, &v);
            dst.check("fmi2SetInteger of the connected inputs", st)?;
        }
        if discrete && !self.bool_src.is_empty() {
            let v = src.inst.borrow_mut().get_boolean(&self.bool_src);
            let v = v.map_err(|st| src.err("fmi2GetBoolean of the connected outputs", st))?;
            let st = dst.inst.get_mut().set_boolean(&self.bool_dst, &v);
            dst.check("fmi2SetBoolean of the connected inputs", st)?;
        }
        Ok(())
    }
}
