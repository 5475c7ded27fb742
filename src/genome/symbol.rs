//! The function and terminal set of Table 1: `I G` and `l f k a b c d e g h i j x`.

use crate::layout;

/// One symbol of a K-expression. The discriminant is its opcode ([`crate::layout`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Symbol {
    /// `l` ascent vector.
    L = layout::OP_L as u8,
    /// `f` facing angle.
    F = layout::OP_F as u8,
    /// `k` velocity.
    K = layout::OP_K as u8,
    /// `a` X coordinate.
    A = layout::OP_A as u8,
    /// `b` Y coordinate.
    B = layout::OP_B as u8,
    /// `c` altitude.
    C = layout::OP_C as u8,
    /// `d` power remaining.
    D = layout::OP_D as u8,
    /// `e` structural integrity.
    E = layout::OP_E as u8,
    /// `g` angle to the highest detected temperature.
    Gt = layout::OP_GT as u8,
    /// `h` angle to detected movement.
    H = layout::OP_H as u8,
    /// `i` distance to the highest detected temperature.
    It = layout::OP_IT as u8,
    /// `j` distance to detected movement.
    J = layout::OP_J as u8,
    /// `x` a constant.
    X = layout::OP_X as u8,
    /// `I` if less than or equal.
    I = layout::OP_I as u8,
    /// `G` if greater than or equal.
    G = layout::OP_G as u8,
}

impl Symbol {
    /// The terminals in Table 1's order.
    pub const TERMINALS: [Symbol; 13] = [
        Symbol::L,
        Symbol::F,
        Symbol::K,
        Symbol::A,
        Symbol::B,
        Symbol::C,
        Symbol::D,
        Symbol::E,
        Symbol::Gt,
        Symbol::H,
        Symbol::It,
        Symbol::J,
        Symbol::X,
    ];
    /// The functions, both of arity 4.
    pub const FUNCTIONS: [Symbol; 2] = [Symbol::I, Symbol::G];

    /// The symbol's opcode: for a sensor terminal, its sensor register.
    pub fn opcode(self) -> u32 {
        self as u32
    }

    /// The symbol with this opcode.
    pub fn from_opcode(op: u32) -> Option<Symbol> {
        Self::TERMINALS
            .iter()
            .chain(Self::FUNCTIONS.iter())
            .copied()
            .find(|s| s.opcode() == op)
    }

    /// Whether this is a function (I or G).
    pub fn is_function(self) -> bool {
        self.opcode() >= layout::OP_FIRST_FUNCTION
    }

    /// Number of arguments: 4 for functions, 0 for terminals.
    pub fn arity(self) -> usize {
        if self.is_function() {
            layout::ARITY as usize
        } else {
            0
        }
    }

    /// The letter of the paper's notation.
    pub fn letter(self) -> char {
        match self {
            Symbol::L => 'l',
            Symbol::F => 'f',
            Symbol::K => 'k',
            Symbol::A => 'a',
            Symbol::B => 'b',
            Symbol::C => 'c',
            Symbol::D => 'd',
            Symbol::E => 'e',
            Symbol::Gt => 'g',
            Symbol::H => 'h',
            Symbol::It => 'i',
            Symbol::J => 'j',
            Symbol::X => 'x',
            Symbol::I => 'I',
            Symbol::G => 'G',
        }
    }

    /// The symbol written with this letter.
    pub fn from_letter(c: char) -> Option<Symbol> {
        Self::TERMINALS
            .iter()
            .chain(Self::FUNCTIONS.iter())
            .copied()
            .find(|s| s.letter() == c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letters_and_opcodes_round_trip() {
        for s in Symbol::TERMINALS.iter().chain(Symbol::FUNCTIONS.iter()) {
            assert_eq!(Symbol::from_letter(s.letter()), Some(*s));
            assert_eq!(Symbol::from_opcode(s.opcode()), Some(*s));
        }
        assert_eq!(Symbol::from_letter('m'), None);
        assert_eq!(Symbol::from_opcode(15), None);
    }

    #[test]
    fn terminal_opcodes_are_sensor_indices() {
        for (i, s) in Symbol::TERMINALS.iter().enumerate() {
            assert_eq!(s.opcode(), i as u32);
            assert!(!s.is_function());
        }
        assert!(Symbol::I.is_function() && Symbol::G.is_function());
    }
}
