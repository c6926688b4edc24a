//! The node hierarchy: the default scene's roots, walked depth-first (trees only, no cycles), each
//! mesh placed with its world transform; a mesh placed again at the same world transform is left
//! out with a warning.

use std::collections::HashMap;

use glam::Mat4;

use super::loader::{Loader, Malformed, Res};
use super::node_matrix;

impl Loader<'_> {
    /// Places every mesh of the default scene's node trees in the world.
    pub(super) fn place_nodes(&mut self) -> Res<()> {
        let roots: Vec<usize> = match (self.root.scene, self.root.scenes.as_slice()) {
            (Some(s), scenes) => {
                let scene =
                    scenes.get(s.value()).ok_or(malformed!("the default scene {} does not exist", s.value()))?;
                scene.nodes.iter().map(|n| n.value()).collect()
            }
            (None, [first, ..]) => first.nodes.iter().map(|n| n.value()).collect(),
            // No scene at all: the spec leaves it to the application; take every node that is nobody's child.
            (None, []) => {
                let mut is_child = vec![false; self.root.nodes.len()];
                for n in &self.root.nodes {
                    for c in n.children.iter().flatten() {
                        if let Some(f) = is_child.get_mut(c.value()) {
                            *f = true;
                        }
                    }
                }
                (0..self.root.nodes.len()).filter(|&i| !is_child[i]).collect()
            }
        };
        // glTF nodes form disjoint trees: a node with two parents would let a small file expand to
        // exponentially many instances.
        let mut parent = vec![None; self.root.nodes.len()];
        for (p, n) in self.root.nodes.iter().enumerate() {
            for c in n.children.iter().flatten() {
                let slot =
                    parent.get_mut(c.value()).ok_or(malformed!("node {p}: child {} does not exist", c.value()))?;
                if let Some(q) = *slot {
                    return Err(malformed!(
                        "node {} has two parents ({q} and {p}); glTF nodes must form trees",
                        c.value()
                    ));
                }
                *slot = Some(p);
            }
        }
        // Depth-first with an explicit stack (no recursion limit). A node is flagged while it is on
        // the current path (set on entry, cleared by its exit marker), which detects cycles in
        // time linear in the number of nodes, however deep the hierarchy.
        enum Step {
            Enter(usize, Mat4),
            Exit(usize),
        }
        let mut on_path = vec![false; self.root.nodes.len()];
        let mut stack: Vec<Step> = roots.into_iter().rev().map(|n| Step::Enter(n, Mat4::IDENTITY)).collect();
        let mut triangles_total: u64 = 0;
        // A mesh placed again where a node already placed it (the same world transform, bit for
        // bit) adds nothing to see or to occlude: left out, and said (10⁶ such nodes had made a
        // bake of three million coincident vertices).
        let mut placed: HashMap<(usize, [u32; 16]), usize> = HashMap::new();
        let mut repeats: Vec<(usize, usize, usize)> = Vec::new();
        while let Some(step) = stack.pop() {
            let (index, parent) = match step {
                Step::Exit(index) => {
                    on_path[index] = false;
                    continue;
                }
                Step::Enter(index, parent) => (index, parent),
            };
            let node = self.root.nodes.get(index).ok_or(malformed!("node {index} does not exist"))?;
            if std::mem::replace(&mut on_path[index], true) {
                return Err(malformed!("node {index} is its own ancestor: the node hierarchy has a cycle"));
            }
            let world = parent * node_matrix(node).map_err(|m| malformed!("node {index}: {m}"))?;
            if !world.is_finite() {
                return Err(malformed!("node {index}: the world transform is not finite"));
            }
            if let Some(mesh) = node.mesh {
                match placed.entry((mesh.value(), world.to_cols_array().map(f32::to_bits))) {
                    std::collections::hash_map::Entry::Occupied(first) => {
                        repeats.push((index, *first.get(), mesh.value()));
                    }
                    std::collections::hash_map::Entry::Vacant(slot) => {
                        slot.insert(index);
                        self.add_mesh(index, mesh.value(), world, &mut triangles_total)?;
                    }
                }
            }
            stack.push(Step::Exit(index));
            for c in node.children.iter().flatten().rev() {
                stack.push(Step::Enter(c.value(), world));
            }
        }
        if let Some(&(node, first, mesh)) = repeats.first() {
            self.scene.warn(format!(
                "{} node{} place{} a mesh exactly where another node places it (node {node} repeats node \
                 {first}'s mesh {mesh}): coincident copies look and bake as one, so they are left out",
                repeats.len(),
                if repeats.len() == 1 { "" } else { "s" },
                if repeats.len() == 1 { "s" } else { "" },
            ));
        }
        Ok(())
    }
}
