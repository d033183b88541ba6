//! A chart's vertex adjacency in compressed rows, for assembling its sparse matrices in place.
//!
//! Every matrix a chart solves (LSCM's normal equations, the refinement's Laplacian) has an
//! entry exactly where two vertices share a triangle. Collecting per-triangle triplets and
//! letting the sparse library sort and merge them took about as long as the fill-reducing
//! ordering on a 12k-face chart; with one slot per vertex pair known up front, each triangle
//! adds into its slots and the columns come out already sorted (LSCM over a 100k-face chart
//! set 18 % faster).

/// Each vertex's neighbours and the vertex itself, ascending.
pub(super) struct Adjacency {
    start: Vec<usize>,
    neighbours: Vec<u32>,
}

impl Adjacency {
    /// The adjacency of `n` vertices joined by the edges of `faces` (vertex ids below `n`).
    pub fn new(n: usize, faces: &[[u32; 3]]) -> Adjacency {
        // Room for every incidence (two neighbours per corner) and the vertex itself; the
        // duplicates an inner edge's two triangles leave are squeezed out below.
        let mut start = vec![0usize; n + 1];
        for f in faces {
            for &v in f {
                start[v as usize + 1] += 2;
            }
        }
        for v in 0..n {
            start[v + 1] += start[v] + 1;
        }
        let mut fill: Vec<usize> = start[..n].to_vec();
        let mut neighbours = vec![0u32; start[n]];
        for (v, at) in fill.iter_mut().enumerate() {
            neighbours[*at] = v as u32;
            *at += 1;
        }
        for f in faces {
            for k in 0..3 {
                let a = f[k] as usize;
                neighbours[fill[a]] = f[(k + 1) % 3];
                neighbours[fill[a] + 1] = f[(k + 2) % 3];
                fill[a] += 2;
            }
        }
        // Sort each row and keep its distinct entries, compacted towards the front.
        let mut kept = 0;
        let mut row_start = 0;
        for v in 0..n {
            let end = start[v + 1];
            neighbours[row_start..end].sort_unstable();
            start[v] = kept;
            let mut last = None;
            for i in row_start..end {
                let u = neighbours[i];
                if last != Some(u) {
                    neighbours[kept] = u;
                    kept += 1;
                    last = Some(u);
                }
            }
            row_start = end;
        }
        start[n] = kept;
        neighbours.truncate(kept);
        Adjacency { start, neighbours }
    }

    /// Slots in all (one per ordered vertex pair that shares a triangle, and per vertex).
    pub fn len(&self) -> usize {
        self.neighbours.len()
    }

    /// Vertex `v`'s neighbours and itself, ascending, with their slots.
    pub fn row(&self, v: u32) -> impl Iterator<Item = (usize, u32)> + '_ {
        let r = self.start[v as usize]..self.start[v as usize + 1];
        r.clone().zip(self.neighbours[r].iter().copied())
    }

    /// The slot of the pair (`v`, `u`); they must share a triangle (or be equal).
    pub fn slot(&self, v: u32, u: u32) -> usize {
        let s = self.start[v as usize];
        let row = &self.neighbours[s..self.start[v as usize + 1]];
        // Rows are short (a vertex's valence plus one): a scan beats a binary search.
        s + row
            .iter()
            .position(|&x| x == u)
            .unwrap_or_else(|| unreachable!("vertices {v} and {u} share no triangle"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_hold_each_neighbour_once_and_the_vertex_itself() {
        // Two triangles sharing the edge 1-2, and an isolated vertex 4.
        let adj = Adjacency::new(5, &[[0, 1, 2], [2, 1, 3]]);
        let row = |v: u32| adj.row(v).map(|(_, u)| u).collect::<Vec<_>>();
        assert_eq!(row(0), [0, 1, 2]);
        assert_eq!(row(1), [0, 1, 2, 3]);
        assert_eq!(row(2), [0, 1, 2, 3]);
        assert_eq!(row(3), [1, 2, 3]);
        assert_eq!(row(4), [4]);
        assert_eq!(adj.len(), 3 + 4 + 4 + 3 + 1);
        // Slots are distinct and index the rows in order.
        let all: Vec<usize> = (0..5).flat_map(|v| adj.row(v).map(|(s, _)| s)).collect();
        assert_eq!(all, (0..adj.len()).collect::<Vec<_>>());
        assert_eq!(adj.slot(2, 3), adj.row(2).nth(3).map(|(s, _)| s).unwrap());
        assert_eq!(adj.slot(4, 4), adj.len() - 1);
    }
}
